// The settled bed hands its whole contact state to the excitation phase
// (SettledBed::contacts): a bed held still after the hand-over stays settled.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "engine/simulate.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

// Largest translational kinetic energy per granule over the snapshots of a run of the
// bed, held still (prescribed link, 1e-12 m/s^2: the scene must name an excitation).
double worst_kinetic_energy_per_granule_J(const DamperScene& s, const SettledBed& bed,
                                          DamperResult& result) {
  double worst = 0;
  RunOptions options;
  options.on_snapshot = [&](const Snapshot& snap) {
    double e = 0;
    for (std::size_t i = 0; i < snap.velocity_m_s->size(); ++i) {
      const double r = (*snap.radius_m)[i];
      const double m = s.granules.material.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
      e += 0.5 * m * (*snap.velocity_m_s)[i].squaredNorm();
    }
    worst = std::max(worst, e / static_cast<double>(snap.velocity_m_s->size()));
  };
  result = run_damper_from(s, bed, options);
  return worst;
}

TEST(SettledBed, HandedOverAndHeldStillKeepsItsKineticEnergyBelowTheSettleThreshold) {
  DamperScene s = testing::small_damper(60, 1e-12);
  s.link.model = LinkModel::prescribed;
  s.numerics.settle_max_s = 0.5;
  s.numerics.duration_s = 0.03;
  s.output.sample_interval_s = 2e-4;
  const SettledBed bed = settle_damper(s);
  ASSERT_TRUE(bed.settle.criterion_met);
  ASSERT_GT(bed.contacts.size(), 60u) << "a settled bed rests on its contacts";
  double stored = 0;
  for (const SettledContact& c : bed.contacts) stored += c.tangential_displacement_m.norm();
  ASSERT_GT(stored, 0.0) << "friction on: the tangential springs carry load";
  DamperResult carried, restarted;
  const double with_histories = worst_kinetic_energy_per_granule_J(s, bed, carried);
  EXPECT_LT(with_histories, s.numerics.settle_kinetic_energy_J);
  // The springs' stored energy is handed over: without the histories the excitation
  // phase starts with the Hertz energy alone.
  SettledBed bare = bed;
  bare.contacts.clear();
  const double without = worst_kinetic_energy_per_granule_J(s, bare, restarted);
  EXPECT_GT(carried.energy.elastic_initial_J, restarted.energy.elastic_initial_J * (1 + 1e-6));
  // Measured, not asserted: in this small bed the slump without histories is slight
  // (the bed rocks with a period of about 28 ms either way).
  std::printf("worst kinetic energy per granule: %.3g J with histories, %.3g J without\n",
              with_histories, without);
}

}  // namespace
}  // namespace granudamp
