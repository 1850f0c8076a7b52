// The damping effect split into added mass and dissipation (engine/rigid_mass.hpp).
#include "engine/rigid_mass.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <variant>

#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

LinkSpec calibrated_link() {
  LinkSpec link;  // Table 1: 18 kg, 3.76e7 N/m, 0.3 m x 40 mm
  link.damping_Ns_per_m = 2676.485;
  return link;
}

// Hand values: 20 log10 |k + icw| / |k - (m0 + mb) w^2 + icw| at 230 Hz for the calibrated
// link, worked out apart from the code (Python, double precision) and quoted to 0.01 dB:
// 19.80 dB bare; the rigid-mass effect 0.65 / 2.07 / 4.94 dB for 0.75 / 1.45 / 2.70 kg.
TEST(RigidMass, CalibratedLinkGivesTheHandValuesAt230Hz) {
  const LinkSpec link = calibrated_link();
  const double bare = bare_transmissibility_dB(link, 230);
  EXPECT_NEAR(bare, 19.80, 0.005);
  EXPECT_DOUBLE_EQ(rigid_mass_transmissibility_dB(link, 230, 0), bare);
  const double masses_kg[] = {0.75, 1.45, 2.70};
  const double effects_dB[] = {0.6527, 2.0667, 4.9398};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(bare - rigid_mass_transmissibility_dB(link, 230, masses_kg[i]), effects_dB[i], 5e-4)
        << masses_kg[i] << " kg";
  }
}

// The two-isolator form (paper eq. (1)) takes the bed's mass the same way:
// |k + icw| / |2k - (m0 + mb) w^2 + 2icw|; the prescribed link does not move relative to
// its drive, so the rigid-mass transmissibility is 0 dB whatever the mass.
TEST(RigidMass, EveryLinkModelAddsTheMassToTheLink) {
  LinkSpec link = calibrated_link();
  link.model = LinkModel::two_isolator;
  const double w = 2 * std::numbers::pi * 230, k = link.stiffness_N_per_m,
               c = link.damping_Ns_per_m;
  const double by_hand =
      20 * std::log10(std::abs(std::complex<double>(k, c * w)) /
                      std::abs(std::complex<double>(2 * k - 19.45 * w * w, 2 * c * w)));
  EXPECT_NEAR(rigid_mass_transmissibility_dB(link, 230, 1.45), by_hand, 1e-9);
  link.model = LinkModel::prescribed;
  EXPECT_EQ(rigid_mass_transmissibility_dB(link, 230, 1.45), 0.0);
}

TEST(RigidMass, SplitAddsUpToTheDampingEffect) {
  DamperResult r;
  r.frequency_Hz = 230;
  r.granule_mass_kg = 1.45;
  r.bare_transmissibility_dB = bare_transmissibility_dB(calibrated_link(), 230);
  r.transmissibility_dB = 12.0;
  r.damping_effect_dB = r.bare_transmissibility_dB - r.transmissibility_dB;
  add_rigid_mass_split(calibrated_link(), r);
  EXPECT_NEAR(r.rigid_mass_damping_effect_dB, 2.0667, 5e-4);
  EXPECT_DOUBLE_EQ(r.rigid_mass_damping_effect_dB + r.dissipative_damping_effect_dB,
                   r.damping_effect_dB);
  EXPECT_DOUBLE_EQ(r.rigid_mass_transmissibility_dB,
                   r.bare_transmissibility_dB - r.rigid_mass_damping_effect_dB);
}

// The DEM limit of the closed form: one 2 kg granule held between the end faces
// (testing::held_granule_scene: friction off and a loose bed would not do, since the bore
// is horizontal and shaken along its axis, so a frictionless granule resting on the bore's
// floor slides and transmits no axial force at all). Its apparent mass at 230 Hz is 2e-4
// above m (about 1e-4 dB); nothing dissipates. Then the DEM must give the rigid-mass
// closed form; the tolerance, 0.01 dB, is the time-integration and steady-state-window
// error of a 0.2 s run.
TEST(RigidMass, AGranuleHeldBetweenTheEndFacesIsTheClosedFormInTheDem) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("granudamp_rigid_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const DamperResult result = run_damper(testing::held_granule_scene(dir));
  std::filesystem::remove_all(dir);
  ASSERT_EQ(result.granule_count, 1);
  ASSERT_NEAR(result.granule_mass_kg, 2.0, 1e-9);
  const LinkSpec link = calibrated_link();
  const double closed_form = rigid_mass_transmissibility_dB(link, 230, 2.0);
  // The mass matters here: 2 kg takes several dB off the bare 19.8 dB at 230 Hz.
  ASSERT_GT(bare_transmissibility_dB(link, 230) - closed_form, 3.0);
  // The result's own field is the closed form of the mass it ran (2 kg to rounding).
  EXPECT_NEAR(result.rigid_mass_transmissibility_dB,
              rigid_mass_transmissibility_dB(link, 230, result.granule_mass_kg), 1e-12);
  EXPECT_NEAR(result.transmissibility_dB, closed_form, 0.01);
  EXPECT_NEAR(result.dissipative_damping_effect_dB, 0.0, 0.01);
  EXPECT_TRUE(result.steady_state_reached);
}

}  // namespace
}  // namespace granudamp
