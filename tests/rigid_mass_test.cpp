// The damping effect split into added mass and dissipation (engine/rigid_mass.hpp).
#include "engine/rigid_mass.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>

#include "engine/simulate.hpp"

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

}  // namespace
}  // namespace granudamp
