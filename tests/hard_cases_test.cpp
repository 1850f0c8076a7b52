// Hard cases that must stay stable (issue 9, section 5), sized to run in seconds.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/error.hpp"
#include "engine/simulate.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

using testing::lead;
using testing::small_damper;
using testing::sphere_mass;

// The paper's run length, 2.5e6 steps (0.5 s at its 2e-7 s step), on a bed of six coarse
// granules at the automatic step: the energy balance closes within 0.1 % (the issue's
// figure). The balance is measured term by term (docs/contact-laws.md), so drift in any
// of them shows.
TEST(HardCases, PaperLengthRunClosesTheEnergyBalanceToAThousandth) {
  DamperScene s = small_damper(6, 5.0);
  const TimeStepBounds b = time_step_bounds(s);
  s.numerics.duration_s = 2.5e6 * b.auto_time_step_s;
  const DamperResult r = run_damper(s);
  EXPECT_GE(r.stats.steps, 2500000);
  EXPECT_TRUE(std::isfinite(r.transmissibility_dB));
  EXPECT_LT(r.energy.relative_balance_error, 1e-3);
  EXPECT_GT(r.energy.dissipated_normal_J + r.energy.dissipated_friction_J, 0.0)
      << "the granules must collide for the balance to test anything";
}

// Steel granules (E = 210 GPa, fifteen times lead's stiffness) at the automatic step.
TEST(HardCases, SteelOnSteelBed) {
  DamperScene s = small_damper(20, 5.0);
  s.granules.material.youngs_modulus_Pa = 210e9;
  s.granules.material.poisson_ratio = 0.3;
  s.granules.material.density_kg_m3 = 7850;
  s.wall.youngs_modulus_Pa = 210e9;
  s.numerics.steady_state_cycles = 2;
  s.numerics.duration_s = 0.01;
  const DamperResult r = run_damper(s);
  EXPECT_TRUE(std::isfinite(r.transmissibility_dB));
  EXPECT_LT(r.energy.relative_balance_error, 0.01);
}

// One granule shot at 5 m/s into a settled bed (the expected impact speed says so, so
// the automatic step resolves it): no overlap beyond the limit (the run would stop), the
// impact's energy went into the bed's dissipation, and the energy balance closes within
// 0.1 % (the figure for a long run). The shot granule touches its neighbours
// when it is shot, so its first step loads their tangential springs with about 40 % of
// its kinetic energy at once: a budget that integrated that exact change by the
// trapezoidal rule, as it does the powers, lost half of it (0.15 of the scale, measured
// before the fix). At a quarter of the step the error falls to about 1e-8, so what is
// left is the integrator's, not the bookkeeping's.
TEST(HardCases, FastImpactIntoASettledBed) {
  DamperScene s = small_damper(30, 1e-12);
  s.link.model = LinkModel::prescribed;
  s.numerics.expected_max_speed_m_s = 10.0;
  s.numerics.steady_state_cycles = 2;
  s.numerics.duration_s = 0.01;
  SettledBed bed = settle_damper(s);
  // The highest granule, shot down (gravity is -y) at 5 m/s.
  int top = 0;
  for (int i = 0; i < static_cast<int>(bed.position_m.size()); ++i) {
    if (bed.position_m[i].y() > bed.position_m[top].y()) top = i;
  }
  const double speed = 5.0;
  bed.velocity_m_s[top] = Vec3(0, -speed, 0);
  const DamperResult r = run_damper_from(s, bed);
  EXPECT_LT(r.energy.relative_balance_error, 1e-3);
  const double kinetic = 0.5 * sphere_mass(6e-3, lead().density_kg_m3) * speed * speed;
  EXPECT_GT(r.energy.dissipated_normal_J + r.energy.dissipated_friction_J, 0.5 * kinetic);
}

// A link 1000x lighter than its bed (HardCases.LinkHundredTimesHeavierAndLighterThanTheGranules
// covers 100x). The link is the other body of every wall contact, so its mode (docs/numerics.md:
// omega^2 = (k + N k_c)/m0, its damping (c + N c_c)/m0) sets the automatic step, about
// 1.2e-9 s here against 4.4e-7 s with a link as heavy as the bed. The test runs one drive
// cycle, the shortest measurement, at that step: an unstable link mode would grow by orders
// of magnitude per cycle and stop the run (the run-time checks) or show in the
// transmissibility. Measured: T 1.2e-5 dB (the bed barely couples in one cycle; its
// rigid-mass closed form is 0.012 dB), balance 2e-10.
TEST(HardCases, LinkThousandTimesLighterThanItsBed) {
  DamperScene s = small_damper(20, 1.0);
  const double bed_kg = 20 * sphere_mass(6e-3, lead().density_kg_m3);
  s.numerics.steady_state_cycles = 1;
  s.numerics.duration_s = 1.0 / s.excitation.frequency_Hz;
  s.numerics.settle_max_s = 0.002;
  s.link.mass_kg = bed_kg;
  const double bound_heavy_s = time_step_bounds(s).stability_bound_s;
  s.link.mass_kg = 1e-3 * bed_kg;
  const DamperResult r = run_damper(s);
  EXPECT_TRUE(r.stats.time_step_auto);
  EXPECT_LE(r.stats.time_step_s, r.stats.stability_bound_s);
  EXPECT_LT(r.stats.stability_bound_s, 0.1 * bound_heavy_s)
      << "the light link's mode, not the granules', must set the step";
  EXPECT_LT(std::abs(r.transmissibility_dB), 0.1);
  EXPECT_LT(r.energy.relative_balance_error, 0.01);
}

}  // namespace
}  // namespace granudamp
