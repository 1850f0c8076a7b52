#pragma once
// The engine's public face: run a scene, get its result.
#include <atomic>
#include <functional>
#include <string_view>

#include "checkpoint.hpp"
#include "result.hpp"
#include "scene.hpp"

namespace granudamp {

struct Progress {
  std::string_view phase;  // "settle", "excite" or "run"
  double fraction = 0;     // of this phase, 0-1
  double simulated_time_s = 0;
  double eta_s = 0;        // wall-clock estimate for the rest of the run
};

// A view of the particles at one output sample, valid only during the callback.
struct Snapshot {
  double t_s = 0;
  std::string_view phase;
  const std::vector<Vec3>* position_m = nullptr;
  const std::vector<Vec3>* velocity_m_s = nullptr;
  const std::vector<double>* radius_m = nullptr;
  const std::vector<int>* contact_count = nullptr;
};

struct RunOptions {
  int threads = 0;  // 0: OpenMP's default
  std::function<void(const Progress&)> on_progress;  // called about once a second
  std::function<void(const Snapshot&)> on_snapshot;  // called at the output sampling
  const std::atomic<bool>* cancel = nullptr;          // checked every few hundred steps
  // Damper runs: checkpoints written and resumed from (engine/checkpoint.hpp).
  const CheckpointOptions* checkpoint = nullptr;
  // Test-only: simulate a damper with zero granules by DEM instead of the closed form.
  bool force_dem_without_granules = false;
};

DamperResult run_damper(const DamperScene& scene, const RunOptions& options = {});

// A poured and settled bed, handed from the settle phase to the excitation phase. A
// sweep settles once for all jobs whose settle_inputs() agree (docs/numerics.md);
// run_damper itself goes through the same hand-over, so a shared bed gives bit-identical
// results to a fresh run.
// One contact of a settled bed with its history, so the tangential springs carry the
// bed's load across the hand-over instead of restarting at zero.
struct SettledContact {
  int a = 0;  // granule
  int b = 0;  // granule b > a, or -1 - wall index (floor 0, ceiling 1, bore 2)
  Vec3 tangential_displacement_m = Vec3::Zero();
  double overlap_m = 0;
};
struct SettledBed {
  std::vector<Vec3> position_m, velocity_m_s, angular_velocity_rad_s;
  std::vector<double> radius_m;
  std::vector<SettledContact> contacts;  // active at the end of settling (may be empty)
  SettleReport settle;
  double end_time_s = 0;  // simulated time the settle phase took
  long steps = 0;
  double wall_time_s = 0;
  // The step a checkpoint of this settling had reached when it resumed from it (0: it
  // settled from the first step). Not part of the bed: a bed read back has 0.
  long resumed_at_step = 0;
};
// Places the granules and settles them with the link held still (no excitation).
SettledBed settle_damper(const DamperScene& scene, const RunOptions& options = {});
// The excitation phase from a settled bed; `bed` must come from settle_damper on a scene
// with the same settle_inputs(), or from an earlier run's `left` (continuation, below).
// With `left`, the bed as this run leaves it is written there, in the link's frame and as
// if the link stood still (granule z and axial velocity less the link's, histories
// kept): the next run of a continuation starts from it as a run starts from a settled bed
// (docs/design-curves.md "Continuation").
DamperResult run_damper_from(const DamperScene& scene, const SettledBed& bed,
                             const RunOptions& options = {}, SettledBed* left = nullptr);
// The scene reduced to what settling depends on (granules, bore geometry, wall, effects,
// contact, the seed and the settle numerics); everything else set to its default. Two
// scenes with equal settle_inputs() settle identically.
DamperScene settle_inputs(const DamperScene& scene);
ParticleResult run_particles(const ParticleScene& scene, const RunOptions& options = {});

// Closed-form transmissibility of the link without granules (docs/model.md "Link dynamics"):
// T = |k + i c w| / |k - m0 w^2 + i c w| for base-excited; the two-isolator form of
// paper eq. (1) for two_isolator; 0 dB for prescribed (z1 = z2).
double bare_transmissibility_dB(const LinkSpec& link, double frequency_Hz);

// The step sizes the engine works with (docs/numerics.md).
struct TimeStepBounds {
  double rayleigh_time_s = 0;       // of the smallest granule
  double contact_time_s = 0;        // Hertz contact duration at the expected max speed
  double stability_bound_s = 0;     // largest stable explicit step
  double auto_time_step_s = 0;      // what "auto" picks
  double expected_max_speed_m_s = 0;
};
TimeStepBounds time_step_bounds(const DamperScene& scene);
TimeStepBounds time_step_bounds(const ParticleScene& scene);

// Throws the Error (with its scene pointer) that a run of `scene` would throw before its
// first step: granules that do not fit, a time step above the stability bound, an
// excitation shorter than its measurement window. Cheap (no simulation), so a sweep checks
// every job before it queues any. A packing file is not read here; a run reports its faults.
void check_runnable(const DamperScene& scene);
void check_runnable(const ParticleScene& scene);

// Thrown when a cancel flag is raised; a cancelled run has no result.
class Cancelled : public std::exception {
 public:
  const char* what() const noexcept override { return "cancelled"; }
};

}  // namespace granudamp
