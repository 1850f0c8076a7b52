#pragma once
// The engine's public face: run a scene, get its result.
#include <atomic>
#include <functional>
#include <string_view>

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
  // Test-only: simulate a damper with zero granules by DEM instead of the closed form.
  bool force_dem_without_granules = false;
};

DamperResult run_damper(const DamperScene& scene, const RunOptions& options = {});
ParticleResult run_particles(const ParticleScene& scene, const RunOptions& options = {});

// Closed-form transmissibility of the link without granules (MODEL.md "Link dynamics"):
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

// Thrown when a cancel flag is raised; a cancelled run has no result.
class Cancelled : public std::exception {
 public:
  const char* what() const noexcept override { return "cancelled"; }
};

}  // namespace granudamp
