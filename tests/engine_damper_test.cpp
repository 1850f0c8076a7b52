// The engine on whole scenes: energy, the link, packing, stability and reproducibility.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <fstream>
#include <random>

#include "engine/error.hpp"
#include "engine/run_setup.hpp"
#include "engine/world.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

using testing::lead;
using testing::small_damper;
using testing::steel;

// A frictionless, elastic gas of 27 spheres in a closed box of six walls.
ParticleScene gas_box() {
  ParticleScene s;
  s.materials["lead"] = lead(1.0, 0.0);
  s.materials["steel"] = steel(1.0, 0.0);
  s.effects = {false, false, false, false};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double box = 0.02, d = 3e-3;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        s.particles.push_back({"lead", d,
                               Vec3(0.004 + 0.006 * i, 0.004 + 0.006 * j, 0.004 + 0.006 * k),
                               Vec3(u(rng), u(rng), u(rng)) * 0.3, Vec3::Zero()});
  for (int axis = 0; axis < 3; ++axis) {
    s.walls.push_back({Vec3::Zero(), Vec3::Unit(axis), "steel"});
    s.walls.push_back({Vec3::Unit(axis) * box, -Vec3::Unit(axis), "steel"});
  }
  return s;
}

// Issue: energy conserved to 1e-6 relative over 1e5 steps. Velocity Verlet is
// symplectic, so the error stays bounded. The step resolves the fastest possible contact
// with 100 steps (half the automatic step): at the automatic step this scene loses
// 2.2e-5 of its energy over 78 contacts, at half of it 5e-8 (docs/numerics.md).
TEST(Energy, ElasticFrictionlessGasConservesEnergy) {
  ParticleScene s = gas_box();
  s.numerics.integrator = IntegratorKind::velocity_verlet;
  const TimeStepBounds b = time_step_bounds(s);
  s.numerics.time_step_s = 0.5 * b.auto_time_step_s;
  s.numerics.duration_s = 1e5 * *s.numerics.time_step_s;
  const ParticleResult r = run_particles(s);
  EXPECT_EQ(r.stats.steps, 100000);
  EXPECT_GT(r.contacts.size(), 20u) << "the gas must actually collide for this to test anything";
  const double e0 = r.energy.kinetic_initial_J + r.energy.elastic_initial_J;
  const double e1 = r.energy.kinetic_final_J + r.energy.elastic_final_J;
  EXPECT_NEAR(e1 / e0, 1.0, 1e-6);
}

// Issue: in a damper run the energy balance closes to 1 % or better.
TEST(Energy, DamperBalanceClosesToOnePercent) {
  for (IntegratorKind kind : {IntegratorKind::velocity_verlet, IntegratorKind::symplectic_euler}) {
    DamperScene s = small_damper(80, 5.0);
    s.numerics.integrator = kind;
    const DamperResult r = run_damper(s);
    EXPECT_GT(r.energy.work_by_link_J, 0.0);
    EXPECT_GT(r.energy.dissipated_normal_J + r.energy.dissipated_friction_J, 0.0);
    EXPECT_LT(r.energy.relative_balance_error, 0.01)
        << (kind == IntegratorKind::velocity_verlet ? "velocity-verlet" : "symplectic-euler");
  }
}

// Issue: the bare link by the DEM path matches the closed form within 0.05 dB from 170
// to 290 Hz (docs/model.md "Link dynamics").
TEST(Link, BareLinkByDemMatchesClosedForm) {
  for (double f = 170; f <= 290; f += 20) {
    DamperScene s = small_damper(0);
    s.excitation.frequency_Hz = f;
    s.numerics.duration_s = 0.3;  // 30 decay times of the calibrated link
    s.numerics.time_step_s = 1e-6;
    s.numerics.steady_state_cycles = 20;
    RunOptions options;
    options.force_dem_without_granules = true;
    options.threads = 1;
    const DamperResult r = run_damper(s, options);
    EXPECT_FALSE(r.closed_form);
    EXPECT_NEAR(r.transmissibility_dB, bare_transmissibility_dB(s.link, f), 0.05) << f << " Hz";
  }
  // And the closed form itself: 19.8 dB at 230 Hz for the calibrated link (docs/model.md).
  DamperScene s = small_damper(0);
  EXPECT_NEAR(bare_transmissibility_dB(s.link, 230), 19.8, 0.01);
  s.link.damping_Ns_per_m = 4.8e3;
  EXPECT_NEAR(bare_transmissibility_dB(s.link, 230), 14.83, 0.01);
}

// The printed two-isolator form of paper eq. (1): its own closed form
// |k + i c w| / |2k - m0 w^2 + 2 i c w|, resonance at sqrt(2k/m0) = 325 Hz (docs/model.md).
TEST(Link, TwoIsolatorModelMatchesItsClosedForm) {
  for (double f : {230.0, 325.0}) {
    DamperScene s = small_damper(0);
    s.link.model = LinkModel::two_isolator;
    s.excitation.frequency_Hz = f;
    s.numerics.duration_s = 0.2;
    s.numerics.time_step_s = 1e-6;
    s.numerics.steady_state_cycles = 20;
    RunOptions options;
    options.force_dem_without_granules = true;
    const DamperResult r = run_damper(s, options);
    const double w = 2 * M_PI * f, k = s.link.stiffness_N_per_m, c = s.link.damping_Ns_per_m;
    const double closed =
        20 * std::log10(std::abs(std::complex<double>(k, c * w)) /
                        std::abs(std::complex<double>(2 * k - s.link.mass_kg * w * w, 2 * c * w)));
    EXPECT_NEAR(bare_transmissibility_dB(s.link, f), closed, 1e-9);
    EXPECT_NEAR(r.transmissibility_dB, closed, 0.05) << f << " Hz";
  }
}

TEST(Link, NoGranulesIsAnsweredByTheClosedForm) {
  DamperScene s = small_damper(0);
  const DamperResult r = run_damper(s);
  EXPECT_TRUE(r.closed_form);
  EXPECT_EQ(r.stats.steps, 0);
  EXPECT_DOUBLE_EQ(r.transmissibility_dB, bare_transmissibility_dB(s.link, 230));
  EXPECT_DOUBLE_EQ(r.damping_effect_dB, 0.0);
}

// Issue: a settled bed with no excitation stays at rest over 1e5 steps. The excitation
// is 1e-12 m/s^2 (the scene must name one), thirteen orders below gravity.
TEST(Stability, SettledBedStaysAtRest) {
  DamperScene s = small_damper(80, 1e-12);
  s.numerics.time_step_s = 5e-7;
  s.numerics.duration_s = 1e5 * 5e-7;
  const DamperResult r = run_damper(s);
  EXPECT_TRUE(r.settle.performed);
  EXPECT_LE(r.energy.kinetic_final_J, r.energy.kinetic_initial_J * (1 + 1e-9) + 1e-15);
}

// Issue: no granule leaves the link at any excitation up to 20 m/s^2. The engine checks
// containment every 64 steps and at the end, and throws if a granule is outside.
TEST(Stability, NoGranuleLeavesTheLinkAtTwentyMetresPerSecondSquared) {
  for (double a : {5.0, 20.0}) {
    DamperScene s = small_damper(120, a);
    EXPECT_NO_THROW({
      const DamperResult r = run_damper(s);
      EXPECT_TRUE(std::isfinite(r.transmissibility_dB));
    }) << a
       << " m/s^2";
  }
}

TEST(Reproducibility, SameSceneAndSeedGiveBitIdenticalResults) {
  DamperScene s = small_damper(80, 2.0);
  s.granules.packing = PackingMethod::random;
  RunOptions options;
  options.threads = 2;
  const DamperResult a = run_damper(s, options);
  const DamperResult b = run_damper(s, options);
  EXPECT_EQ(a.transmissibility_dB, b.transmissibility_dB);
  EXPECT_EQ(a.energy.dissipated_friction_J, b.energy.dissipated_friction_J);
  EXPECT_EQ(a.series.back().floor_force_N, b.series.back().floor_force_N);
  s.numerics.seed = 2;
  const DamperResult c = run_damper(s, options);
  EXPECT_NE(a.transmissibility_dB, c.transmissibility_dB) << "the seed must matter";
}

TEST(TimeStep, StepAboveStabilityBoundIsRefusedWithTheBound) {
  DamperScene s = small_damper(20);
  const TimeStepBounds b = time_step_bounds(s);
  s.numerics.time_step_s = 2 * b.stability_bound_s;
  try {
    run_damper(s);
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/numerics/time_step_s");
    EXPECT_NE(std::string(e.what()).find(number_text(b.stability_bound_s)), std::string::npos)
        << e.what();
  }
  s.numerics.allow_unstable_time_step = true;
  s.numerics.time_step_s = 1.01 * b.stability_bound_s;
  s.numerics.duration_s = 0.03;
  try {
    const DamperResult r = run_damper(s);
    EXPECT_FALSE(r.stats.warnings.empty());
  } catch (const Error&) {
    // Running above the bound may blow up; what matters is that it was allowed to start
    // and that it failed with an engine error, not a crash or a NaN result.
  }
}

TEST(TimeStep, AutoStepIsWellInsideTheBoundAndResolvesContacts) {
  const TimeStepBounds b = time_step_bounds(small_damper(20));
  EXPECT_LE(b.auto_time_step_s, 0.5 * b.stability_bound_s);  // kStabilitySafety
  EXPECT_LE(b.auto_time_step_s, b.contact_time_s / 50);
  EXPECT_GT(b.auto_time_step_s, 0.0);
}

TEST(HardCases, StepAtNineTenthsOfTheBoundIsStable) {
  ParticleScene s = testing::head_on_pair(1.0, 0.5, NormalTension::clip);
  const TimeStepBounds b = time_step_bounds(s);
  s.numerics.time_step_s = 0.9 * b.stability_bound_s;
  s.numerics.duration_s = 1e-4;
  const ParticleResult r = run_particles(s);
  const double ratio = r.particles[1].velocity_m_s.x() - r.particles[0].velocity_m_s.x();
  EXPECT_GT(ratio, 0.0);
  EXPECT_LT(ratio, 1.0);  // energy did not grow
}

TEST(HardCases, TenMetresPerSecondIntoTheWall) {
  ParticleScene s = testing::sphere_on_wall(10.0, 0.0, 0.04, 0.3);
  s.numerics.duration_s = 1e-4;
  const ParticleResult r = run_particles(s);
  ASSERT_EQ(r.contacts.size(), 1u);
  EXPECT_LT(r.contacts[0].peak_overlap_m, 0.25 * 1.5e-3);
  EXPECT_GT(r.particles[0].velocity_m_s.z(), 0.0);
  EXPECT_LT(r.particles[0].velocity_m_s.z(), 10.0 * 0.06);
}

TEST(HardCases, OneGranule) {
  const DamperResult r = run_damper(small_damper(1, 5.0));
  EXPECT_EQ(r.granule_count, 1);
  EXPECT_TRUE(std::isfinite(r.transmissibility_dB));
  EXPECT_LT(r.energy.relative_balance_error, 0.01);
}

TEST(HardCases, LinkHundredTimesHeavierAndLighterThanTheGranules) {
  for (double ratio : {100.0, 0.01}) {
    DamperScene s = small_damper(60, 1.0);
    const double granules_kg = 60 * testing::sphere_mass(6e-3, lead().density_kg_m3);
    s.link.mass_kg = ratio * granules_kg;
    const DamperResult r = run_damper(s);
    EXPECT_TRUE(std::isfinite(r.transmissibility_dB)) << ratio;
    EXPECT_LT(r.energy.relative_balance_error, 0.01) << ratio;
  }
}

TEST(HardCases, FrictionZeroAndTwo) {
  for (double mu : {0.0, 2.0}) {
    DamperScene s = small_damper(80, 5.0);
    s.granules.material.friction = mu;
    s.granules.friction_wall = mu;
    const DamperResult r = run_damper(s);
    EXPECT_LT(r.energy.relative_balance_error, 0.01) << mu;
    if (mu == 0) {
      EXPECT_LT(r.energy.dissipated_friction_J, 1e-3 * r.energy.dissipated_normal_J);
    }
  }
}

TEST(Packing, DenseBedAtTheLargestFillRuns) {
  DamperScene s = small_damper(0, 2.0);
  s.granules.count.reset();
  s.granules.fill_ratio = 1.0;
  const DamperResult r = run_damper(s);
  EXPECT_GT(r.granule_count, 100);
  EXPECT_LT(r.energy.relative_balance_error, 0.01);
}

TEST(Packing, CountThatDoesNotFitIsRefusedWithTheMostThatFits) {
  DamperScene s = small_damper(1000000);
  try {
    run_damper(s);
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/granules/count");
    EXPECT_NE(std::string(e.what()).find("at most"), std::string::npos) << e.what();
  }
}

// The paper's table: filling ratio 100 % = 2.9 kg of 3 mm lead = 17,994 granules, which
// docs/model.md says cannot fit; the refusal must say so.
TEST(Packing, PaperMassOfThreeMillimetreGranulesDoesNotFit) {
  DamperScene s;
  s.granules.mass_kg = 2.9;
  s.granules.material = lead();
  try {
    run_damper(s);
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/granules/mass_kg");
  }
}

TEST(Prescribed, RigidlyHeldMassHasItsOwnApparentMass) {
  // Granules wedged by friction move with the link at low excitation: the apparent mass
  // approaches the bed's mass (tolerance 30 %: a loose bed is not rigid).
  DamperScene s = small_damper(120, 0.5);
  s.link.model = LinkModel::prescribed;
  const DamperResult r = run_damper(s);
  ASSERT_TRUE(r.apparent_mass_kg.has_value());
  EXPECT_NEAR(*r.apparent_mass_kg / r.granule_mass_kg, 1.0, 0.3);
  EXPECT_TRUE(std::isfinite(*r.dissipated_power_W));
}

}  // namespace
}  // namespace granudamp

namespace granudamp {
namespace {

// A packing written by another code (LAMMPS `write_dump ... custom id x y z radius`) is
// simulated as it is: same count, no settling.
TEST(Packing, StartsFromALammpsDumpAsItIs) {
  const std::string path = ::testing::TempDir() + "/packing.dump";
  {
    std::ofstream out(path);
    out << "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS ff ff ff\n"
           "-0.02 0.02\n-0.02 0.02\n0 0.05\nITEM: ATOMS id x y z radius\n"
           "1 0 -0.016 0.004 0.003\n2 0.0065 -0.0145 0.004 0.003\n3 0 -0.016 0.0105 0.003\n";
  }
  DamperScene s = testing::small_damper(0, 1.0);
  s.granules.count.reset();
  s.granules.packing_file = path;
  const DamperResult r = run_damper(s);
  EXPECT_EQ(r.granule_count, 3);
  EXPECT_FALSE(r.settle.performed);
  EXPECT_EQ(r.settle.source, path);
  EXPECT_NEAR(r.granule_mass_kg, 3 * testing::sphere_mass(6e-3, lead().density_kg_m3), 1e-12);
}

TEST(Packing, SphereOutsideTheLinkInAPackingFileIsRefusedWithItsLine) {
  const std::string path = ::testing::TempDir() + "/outside.csv";
  {
    std::ofstream out(path);
    out << "x,y,z,radius\n0,0,0.01,0.003\n0.019,0,0.01,0.003\n";
  }
  DamperScene s = testing::small_damper(0, 1.0);
  s.granules.count.reset();
  s.granules.packing_file = path;
  try {
    run_damper(s);
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/granules/packing_file");
    EXPECT_NE(std::string(e.what()).find(path + ":3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace granudamp

namespace granudamp {
namespace {

// A sweep settles once for every job with the same settle inputs: handing a bed settled
// for one excitation to another gives bit-identical results to a fresh run of it.
TEST(SettleSharing, SharedBedGivesTheSameResultAsAFreshRun) {
  DamperScene a = testing::small_damper(60, 1.0);
  DamperScene b = a;
  b.excitation.acceleration_m_s2 = 3.0;
  b.link.mass_kg = 12.0;
  const auto key = [](const DamperScene& s) {
    const DamperScene k = settle_inputs(s);
    return std::make_tuple(k.granules.count, k.link.length_m, k.numerics.seed,
                           k.excitation.acceleration_m_s2, k.link.mass_kg);
  };
  EXPECT_EQ(key(a), key(b)) << "excitation and link dynamics are not settle inputs";
  DamperScene c = a;
  c.numerics.seed = 9;
  EXPECT_NE(key(a), key(c)) << "the seed is";

  const SettledBed bed = settle_damper(a);
  EXPECT_TRUE(bed.settle.performed);
  const DamperResult shared = run_damper_from(b, bed);
  const DamperResult fresh = run_damper(b);
  EXPECT_EQ(shared.transmissibility_dB, fresh.transmissibility_dB);
  EXPECT_EQ(shared.energy.dissipated_friction_J, fresh.energy.dissipated_friction_J);
  EXPECT_EQ(shared.settle.steps, fresh.settle.steps);
}

}  // namespace
}  // namespace granudamp

namespace granudamp {
namespace {

// Issue: an overlap beyond the stated fraction of the radius stops the job with an error
// naming the time, the step, the particle and the likely cause.
// The time left that a run reports (Progress::eta_s), from the rate of the clock's own
// work. Closed form: 10 s took the run from 0.5 to 0.75 of its steps (a settled bed's
// steps count as done before the excitation's clock starts), so the last 0.25 takes 10 s.
// Counting the 0.5 as done in those 10 s said 3.3 s: the excitation of the paper scene
// after its settling showed "about 24 min left" with about an hour to go.
TEST(RunProgress, TimeLeftComesFromTheClocksOwnWork) {
  EXPECT_NEAR(granudamp::remaining_s(10.0, 0.5, 0.75), 10.0, 1e-12);
  EXPECT_NEAR(granudamp::remaining_s(10.0, 0.0, 0.25), 30.0, 1e-12);  // one clock from 0
  EXPECT_NEAR(granudamp::remaining_s(5.0, 0.2, 1.0), 0.0, 1e-12);     // done
  EXPECT_LT(granudamp::remaining_s(1.0, 0.5, 0.5), 0.0) << "nothing done yet: not known";
}

TEST(RunChecks, OverlapBeyondTheLimitStopsWithTimeStepParticleAndCause) {
  ParticleScene s = testing::head_on_pair(0.1, 0.5, NormalTension::clip);
  s.particles[1].position_m.x() = s.particles[0].position_m.x() + 0.6 * 3e-3;  // 40 % of d
  s.numerics.duration_s = 1e-5;
  try {
    run_particles(s);
    FAIL() << "expected the overlap check to stop the run";
  } catch (const Error& e) {
    const std::string what = e.what();
    for (const char* part :
         {"t = ", "step ", "particle 0", "particle 1", "max_overlap_fraction", "likely cause"}) {
      EXPECT_NE(what.find(part), std::string::npos) << part << " missing from: " << what;
    }
  }
}

}  // namespace
}  // namespace granudamp
