#pragma once
// Pieces shared by run_damper and run_particles (internal to the engine).
#include <chrono>
#include <complex>
#include <vector>

#include "simulate.hpp"
#include "stepper.hpp"
#include "world.hpp"

namespace granudamp {

double choose_time_step(const Numerics& numerics, const TimeStepBounds& bounds, RunStats& stats);

// How a damper run samples its excitation at step dt: the steps it runs, one link sample
// every `stride` steps, and the measurement window (the last steady_state_cycles whole
// cycles, docs/model.md "What is measured") in samples. Throws Error at
// /numerics/duration_s when the excitation is shorter than that window, so the run and
// check_runnable refuse the same scenes.
struct ExcitationSampling {
  long excite_steps = 0;
  int stride = 1;
  std::size_t samples = 0;
  std::size_t per_window = 0;
  // numerics.stop's window (window_cycles whole cycles) in samples; 0 without a rule.
  std::size_t per_stop_window = 0;
};
ExcitationSampling excitation_sampling(const DamperScene& s, double dt);

// Tsuji alpha for a material, from its damping_alpha or its restitution (through the
// restitution map of the scene's normal law and normal tension).
double material_alpha(const Material& m, const ContactOptions& contact);
// Tsuji alpha giving restitution e under the scene's normal law and normal tension.
double restitution_alpha(double restitution, const ContactOptions& contact);
// A pair's constants with the scene's own law parameters (the linear law's stiffness).
PairConstants with_scene_laws(PairConstants p, const ContactOptions& contact);
// The granule-granule and granule-wall constants of a damper scene, each surface with its
// own alpha (the granules', the wall's from wall.restitution) and the scene's law
// parameters: what the run's World holds and the time-step bound takes.
struct DamperPairConstants {
  PairConstants granule, wall;
};
DamperPairConstants damper_pair_constants(const DamperScene& s);
// Restitution, friction and rolling friction of a material pair of a particle scene: the
// scene's pairs table, else the mixing rule (geometric mean of the two materials' values;
// when either gives damping_alpha instead of restitution, the mean of the two alphas).
PairConstants particle_pair_constants(const ParticleScene& s, const std::string& a,
                                      const std::string& b);

// Least-squares fit of samples y(t) ~ C + Re(Y exp(i w t)); returns Y.
std::complex<double> fit_sinusoid(const std::vector<double>& t_s, const std::vector<double>& y,
                                  double omega_rad_s);

// Wall clock, progress reporting about once a second, and the cancel flag.
// The wall time left, from `elapsed_s` spent going from `first_fraction` to `fraction` of
// the whole run: the rate of this clock's own steps times what is left. A clock that
// starts after work done elsewhere (the excitation after a settled bed, its steps counted
// as done) must not count that work as done in its own time.
double remaining_s(double elapsed_s, double first_fraction, double fraction);

class RunClock {
 public:
  explicit RunClock(const RunOptions& options) : options_(options) {}
  // Call every step; reports progress and checks cancellation every 256 steps.
  void tick(long step, std::string_view phase, double fraction, double simulated_s,
            double overall_fraction);
  double elapsed_s() const;

 private:
  const RunOptions& options_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  double last_report_s_ = -1;
  double first_fraction_ = -1;  // the overall fraction at this clock's first tick
};

}  // namespace granudamp
