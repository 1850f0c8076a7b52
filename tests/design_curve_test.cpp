// Design curves (engine/design_curve.hpp, docs/design-curves.md): a bed's apparent-mass
// map put through the link's closed form, checked against closed forms and the DEM.
#include "engine/design_curve.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <complex>
#include <filesystem>
#include <numbers>

#include "engine/error.hpp"
#include "engine/rigid_mass.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

LinkSpec calibrated_link(LinkModel model = LinkModel::base_excited) {
  LinkSpec link;  // Table 1: 18 kg, 3.76e7 N/m
  link.damping_Ns_per_m = 2676.485;
  link.model = model;
  return link;
}

ExcitationSpec drive(double frequency_Hz, double acceleration_m_s2) {
  ExcitationSpec e;
  e.frequency_Hz = frequency_Hz;
  e.acceleration_m_s2 = acceleration_m_s2;
  return e;
}

// A map of one constant mass over 150-350 Hz and 0.01-1000 m/s^2.
ApparentMassMap constant_map(std::complex<double> mass_kg) {
  return ApparentMassMap({150, 350}, {0.01, 1000}, std::vector(4, mass_kg), std::vector(4, 0.0));
}

// No bed (M = 0) and a rigid bed (M = its mass, real) are the link's own closed forms
// (docs/model.md "Bare link, closed form", engine/rigid_mass.hpp), exactly, for both link
// models and across the band: one stable branch each.
TEST(DesignCurve, NoBedAndARigidBedGiveTheLinksClosedForms) {
  for (LinkModel model : {LinkModel::base_excited, LinkModel::two_isolator}) {
    const LinkSpec link = calibrated_link(model);
    for (double f : {170.0, 230.0, 290.0}) {
      const auto bare = predict_link(link, drive(f, 1.0), constant_map(0.0));
      ASSERT_EQ(bare.size(), 1u);
      EXPECT_TRUE(bare[0].stable);
      EXPECT_NEAR(bare[0].transmissibility_dB, bare_transmissibility_dB(link, f), 1e-9) << f;
      EXPECT_NEAR(bare[0].damping_effect_dB, 0.0, 1e-9);
      EXPECT_EQ(bare[0].contact_force_amplitude_N, 0.0);
      const auto rigid = predict_link(link, drive(f, 1.0), constant_map(2.7));
      ASSERT_EQ(rigid.size(), 1u);
      EXPECT_NEAR(rigid[0].transmissibility_dB, rigid_mass_transmissibility_dB(link, f, 2.7), 1e-9);
      // The force that carries 2.7 kg along at the link's acceleration.
      EXPECT_NEAR(rigid[0].contact_force_amplitude_N, 2.7 * rigid[0].link_acceleration_m_s2,
                  1e-9 * rigid[0].contact_force_amplitude_N);
    }
  }
}

// A dissipative mass (M = m - i m_d) is the closed form with m added to m0 and w m_d to c:
// |k + i w c| / |k - (m0 + m) w^2 + i w (c + w m_d)| (docs/results.md "Mass and dissipation").
TEST(DesignCurve, ADissipativeMassIsExtraDamping) {
  const LinkSpec link = calibrated_link();
  const double f = 230, w = 2 * std::numbers::pi * f, m = 0.62, md = 0.60;
  const auto p = predict_link(link, drive(f, 1.0), constant_map({m, -md}));
  ASSERT_EQ(p.size(), 1u);
  const double k = link.stiffness_N_per_m, c = link.damping_Ns_per_m;
  const double by_hand =
      20 * std::log10(std::abs(std::complex<double>(k, w * c)) /
                      std::abs(std::complex<double>(k - (link.mass_kg + m) * w * w, w * (c + w * md))));
  EXPECT_NEAR(p[0].transmissibility_dB, by_hand, 1e-9);
}

// A softening bed: rigid (2.7 kg) below 6 m/s^2, gone (0 kg) above 9 m/s^2, between the two
// linear in ln A. Driven at 1 m/s^2 and 230 Hz, the rigid link + bed answers 5.6 m/s^2
// (inside the rigid part) and the bare link 9.8 m/s^2 (inside the free part): both are
// fixed points, stable, with a third, unstable one between them where the curve crosses.
TEST(DesignCurve, ASofteningBedHasBothBranchesAndTheUnstableOneBetween) {
  const LinkSpec link = calibrated_link();
  const std::vector<double> a = {1, 6, 9, 20};
  std::vector<std::complex<double>> mass;
  for (int f = 0; f < 2; ++f) mass.insert(mass.end(), {2.7, 2.7, 0.0, 0.0});
  const ApparentMassMap map({220, 240}, a, mass, std::vector(8, 0.0));
  const auto branches = predict_link(link, drive(230, 1.0), map);
  ASSERT_EQ(branches.size(), 3u);
  EXPECT_NEAR(branches[0].transmissibility_dB, rigid_mass_transmissibility_dB(link, 230, 2.7), 1e-9);
  EXPECT_LT(branches[0].link_acceleration_m_s2, 6.0);
  EXPECT_NEAR(branches[2].transmissibility_dB, bare_transmissibility_dB(link, 230), 1e-9);
  EXPECT_GT(branches[2].link_acceleration_m_s2, 9.0);
  EXPECT_GT(branches[1].link_acceleration_m_s2, 6.0);
  EXPECT_LT(branches[1].link_acceleration_m_s2, 9.0);
  EXPECT_TRUE(branches[0].stable);
  EXPECT_FALSE(branches[1].stable);
  EXPECT_TRUE(branches[2].stable);
}

// Interpolation: linear in f, linear in ln A, exact at the grid points.
TEST(DesignCurve, TheMapInterpolatesLinearlyInFrequencyAndLogAcceleration) {
  const ApparentMassMap map({200, 300}, {1, 100}, {1.0, 3.0, 2.0, 4.0}, {0.1, 0.1, 0.2, 0.2});
  EXPECT_DOUBLE_EQ(map.mass_kg(200, 1).real(), 1.0);
  EXPECT_DOUBLE_EQ(map.mass_kg(300, 100).real(), 4.0);
  EXPECT_NEAR(map.mass_kg(200, 10).real(), 2.0, 1e-12);   // halfway in ln A
  EXPECT_NEAR(map.mass_kg(250, 1).real(), 1.5, 1e-12);    // halfway in f
  EXPECT_NEAR(map.mass_kg(250, 10).real(), 2.5, 1e-12);
  EXPECT_NEAR(map.uncertainty_kg(250, 10), 0.15, 1e-12);
}

// Outside the map: refused with the range, never extrapolated.
TEST(DesignCurve, OutsideTheMapIsRefusedWithItsRange) {
  const LinkSpec link = calibrated_link();
  const ApparentMassMap map({220, 240}, {1, 20}, std::vector<std::complex<double>>(4, 0.5),
                            std::vector(4, 0.0));
  try {
    predict_link(link, drive(250, 1.0), map);
    FAIL() << "250 Hz is outside [220, 240] Hz";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/excitation/frequency_Hz");
    EXPECT_NE(std::string(e.what()).find("[220, 240] Hz"), std::string::npos) << e.what();
  }
  // 10 m/s^2 at the base of a 19 dB link: about 90 m/s^2 at the link, above 20.
  try {
    predict_link(link, drive(230, 10.0), map);
    FAIL() << "the link's acceleration is above the map's";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/excitation/acceleration_m_s2");
    EXPECT_NE(std::string(e.what()).find("above"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[1, 20] m/s^2"), std::string::npos) << e.what();
  }
  LinkSpec rig = link;
  rig.model = LinkModel::prescribed;
  EXPECT_THROW(predict_link(rig, drive(230, 1.0), map), Error);
  EXPECT_THROW(ApparentMassMap({240, 220}, {1}, {0.0, 0.0}, {0.0, 0.0}), Error)
      << "frequencies must increase";
}

// The whole path through the DEM: the held granule (a rigid 2 kg bed,
// testing::held_granule_scene) characterised on the rig gives M = 2 kg at every grid
// point (2e-4 relative from its contact springs' 16 kHz mode, 1e-3 allowed for the time
// integration and the fit), no dissipative part, and the coupled link predicted from the
// map is the rigid-mass closed form within 0.01 dB, the tolerance of the same check run
// coupled (RigidMass.AGranuleHeldBetweenTheEndFacesIsTheClosedFormInTheDem). On the rig the
// link starts on its moving path, which rings the granule's contact mode; with restitution
// 1 that ringing never decays and aliases into the 64 samples a cycle (measured: M 1.97 kg,
// 0.03-0.14 kg from window to window), so the contacts here have restitution 0.5, whose
// dashpot damps the 16 kHz mode within a millisecond and dissipates nothing measurable at
// 230 Hz (the granule moves a few nanometres against the end caps).
TEST(DesignCurve, AHeldGranuleCharacterisedOnTheRigPredictsTheRigidClosedForm) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("granudamp_curve_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const DamperScene scene = testing::held_granule_scene(dir, 0.2, 0.5);
  RunOptions options;
  options.threads = 1;
  std::size_t told = 0;
  const Characterisation c = characterise_bed(
      scene, {{220, 240}, {2, 20}}, options,
      [&](std::size_t index, std::size_t total, const CharacterisedPoint&) {
        EXPECT_EQ(index, told++);
        EXPECT_EQ(total, 4u);
      });
  std::filesystem::remove_all(dir);
  ASSERT_EQ(c.points.size(), 4u);
  EXPECT_EQ(told, 4u);
  for (const CharacterisedPoint& p : c.points) {
    EXPECT_NEAR(p.mass_kg.real(), 2.0, 2e-3) << p.frequency_Hz << " Hz, " << p.acceleration_m_s2;
    EXPECT_NEAR(p.mass_kg.imag(), 0.0, 2e-3);
    EXPECT_LT(p.uncertainty_kg, 2e-3);
    EXPECT_TRUE(p.result.series.empty()) << "the map keeps no series";
  }
  const auto branches = predict_link(calibrated_link(), drive(230, 1.0), c.map());
  ASSERT_EQ(branches.size(), 1u);
  EXPECT_NEAR(branches[0].transmissibility_dB,
              rigid_mass_transmissibility_dB(calibrated_link(), 230, 2.0), 0.01);
}

// run_damper_from's `left` (continuation): the bed as a rig run leaves it, in the link's
// frame and as if the link stood still. The held granule moves with the link (its contact
// springs deflect by nanometres at 20 m/s^2), so in that frame it is where it was settled,
// within 1e-8 m, and at rest within 1e-4 m/s. The run ends an eighth of a cycle past a
// half cycle, where the link is 0.71 of its 9.6 um amplitude away from home and moving at
// 0.71 of its 13.8 mm/s: without the shift the granule would be microns off and moving at
// millimetres a second. Its contacts with both end caps are kept with their histories.
TEST(DesignCurve, ARigRunLeavesTheBedInTheLinksFrameForTheNextStep) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("granudamp_left_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  DamperScene scene = testing::held_granule_scene(dir, 0.05 + 0.125 / 230, 0.5);
  scene.link.model = LinkModel::prescribed;
  scene.excitation.acceleration_m_s2 = 20;
  scene.output.sample_interval_s = 1e-5;
  RunOptions options;
  options.threads = 1;
  const SettledBed bed = settle_damper(scene, options);  // reads the packing file
  std::filesystem::remove_all(dir);
  SettledBed left;
  const DamperResult r = run_damper_from(scene, bed, options, &left);
  ASSERT_GE(r.series.size(), 2u);
  const SeriesSample& last = r.series.back();
  const SeriesSample& before = r.series[r.series.size() - 2];
  ASSERT_GT(std::abs(last.z1_m), 5e-6) << "the link is away from home at the end";
  ASSERT_GT(std::abs((last.z1_m - before.z1_m) / (last.t_s - before.t_s)), 3e-3)
      << "and moving";
  ASSERT_EQ(left.position_m.size(), 1u);
  EXPECT_NEAR(left.position_m[0].z(), bed.position_m[0].z(), 1e-8);
  EXPECT_NEAR(left.velocity_m_s[0].z(), 0.0, 1e-4);
  EXPECT_EQ(left.radius_m, bed.radius_m);
  EXPECT_EQ(left.contacts.size(), 2u) << "floor and ceiling";
  EXPECT_EQ(left.end_time_s, r.stats.simulated_time_s);
  // The next step from it starts as a run from a settled bed does, and measures the same
  // rigid 2 kg (the tolerance of the characterisation test below).
  const DamperResult next = run_damper_from(scene, left, options);
  EXPECT_NEAR(next.apparent_mass_kg.value_or(0.0), 2.0, 2e-3);
}

// Continuation through the grid on the held granule: each frequency's accelerations up
// and down again, each step from the bed the step before left. A rigid bed has no memory,
// so the way down measures what the way up did: M = 2 kg at every point (2e-3, as above)
// and a hysteresis under 2e-3 kg where a point is visited twice; the top acceleration,
// visited once, has none (NaN, unknown). on_point is told the map's four points, in order.
TEST(DesignCurve, AContinuationStepsUpAndDownAndMeasuresTheHysteresis) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("granudamp_cont_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const DamperScene scene = testing::held_granule_scene(dir, 0.05, 0.5);
  RunOptions options;
  options.threads = 1;
  std::size_t told = 0;
  CharacteriseGrid grid{{220, 240}, {2, 20}};
  grid.continuation = true;
  const Characterisation c = characterise_bed(
      scene, grid, options, [&](std::size_t index, std::size_t total, const CharacterisedPoint&) {
        EXPECT_EQ(index, told++);
        EXPECT_EQ(total, 4u);
      });
  EXPECT_EQ(told, 4u);
  EXPECT_TRUE(c.continuation);
  ASSERT_EQ(c.points.size(), 4u);
  for (const CharacterisedPoint& p : c.points) {
    EXPECT_NEAR(p.mass_kg.real(), 2.0, 2e-3) << p.frequency_Hz << " Hz, " << p.acceleration_m_s2;
    EXPECT_NEAR(p.mass_kg.imag(), 0.0, 2e-3);
    if (p.acceleration_m_s2 == 2) {
      EXPECT_LT(p.hysteresis_kg, 2e-3) << p.frequency_Hz << " Hz";
    } else {
      EXPECT_TRUE(std::isnan(p.hysteresis_kg)) << "the top is visited once";
    }
  }
  // Each step starts where the one before ended: the 240 Hz points come after the 220 Hz
  // way up and down, three steps of 0.05 s (plus the settle).
  EXPECT_GT(c.points[2].result.stats.simulated_time_s, c.points[1].result.stats.simulated_time_s + 0.09);
  // Its cost: six steps of the full 0.05 s (no stop rule), the two ways down included.
  EXPECT_NEAR(c.excitation_s, 6 * 0.05, 1e-9);

  // step_s holds every step after the first that long: 0.05 s, then five of 0.046 s (the
  // measurement window of 10 cycles at 220 Hz fits in it); the same rigid 2 kg.
  grid.step_s = 0.046;
  const Characterisation held = characterise_bed(scene, grid, options);
  EXPECT_NEAR(held.excitation_s, 0.05 + 5 * 0.046, 1e-9);
  EXPECT_NEAR(held.points[0].result.stop.time_s, 0.05, 1e-12) << "the first step is the scene's";
  EXPECT_NEAR(held.points[3].result.stop.time_s, 0.046, 1e-12);
  for (const CharacterisedPoint& p : held.points) EXPECT_NEAR(p.mass_kg.real(), 2.0, 2e-3);
  // Without continuation a step_s has no step to hold: refused at its field.
  grid.continuation = false;
  try {
    characterise_bed(scene, grid, options);
    FAIL() << "step_s without continuation";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/step_s") << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace granudamp
