// The packing generators (engine/packing.hpp, docs/model.md "Packing generators"): a poured
// bed reaches the lattice's granule count in the same link, where random insertion jams
// well short of it, and leaves every granule inside the bore and untouched.
#include "engine/packing.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "engine/error.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"

namespace {

using granudamp::LinkSpec;
using granudamp::PackingMethod;
using granudamp::Sphere;

// quick.json's link (the default bore: D = 0.04 m, L = 0.3 m) and its 6 mm granules.
constexpr double kDiameter_m = 0.006;

// The smallest centre distance over all pairs (brute force, independent of the generator's
// cell grid) and the largest excursion beyond the bore, in m.
double closest_pair_m(const std::vector<Sphere>& s) {
  double closest = INFINITY;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j)
      closest = std::min(closest, (s[i].centre_m - s[j].centre_m).norm());
  return closest;
}

double worst_excursion_m(const std::vector<Sphere>& s, const LinkSpec& link) {
  double worst = -INFINITY;
  for (const Sphere& p : s) {
    const double radial = std::hypot(p.centre_m.x(), p.centre_m.y()) + p.radius_m;
    worst = std::max({worst, radial - 0.5 * link.inner_diameter_m, p.radius_m - p.centre_m.z(),
                      p.centre_m.z() + p.radius_m - link.length_m});
  }
  return worst;
}

TEST(PouredPacking, ReachesTheLatticesCountWhereRandomInsertionCannot) {
  const LinkSpec link;
  const auto lattice = granudamp::packing_sites(link, kDiameter_m, PackingMethod::lattice, 1);
  const auto random = granudamp::packing_sites(link, kDiameter_m, PackingMethod::random, 1);
  const auto poured = granudamp::packing_sites(link, kDiameter_m, PackingMethod::poured, 1);
  // docs/model.md: 1,551 lattice sites and about 965 by random insertion for 6 mm granules.
  EXPECT_EQ(lattice.size(), 1551u);
  EXPECT_LT(static_cast<double>(random.size()), 0.7 * static_cast<double>(lattice.size()))
      << "random insertion jams short of the lattice";
  EXPECT_EQ(poured.size(), lattice.size()) << "the poured bed stops at the lattice's count";
  // Untouched (at least 0.5 % of a diameter apart, the generator's promise) and inside.
  EXPECT_GE(closest_pair_m(poured), kDiameter_m * 1.005);
  EXPECT_LE(worst_excursion_m(poured, link), 0.0);
}

TEST(PouredPacking, FillsANarrowBoreToARandomPackingNotToAThirdOfIt) {
  // The paper's 3 mm lead in the default 40 mm bore (13 diameters across), 50 mm of it:
  // the lattice places 2,651 granules (packing fraction 0.60). A random loose packing of
  // spheres fills about 0.55 of the space, less beside walls, so a poured bed is asked to
  // hold at least 0.75 of the lattice (fraction >= 0.45); the generator measured 0.86.
  // Before the Monte Carlo settling it handed on 0.40 (overlaps it could not push apart
  // were dropped), far below what a poured bed holds.
  LinkSpec link;
  link.length_m = 0.05;
  constexpr double kSmall_m = 0.003;
  const auto lattice = granudamp::packing_sites(link, kSmall_m, PackingMethod::lattice, 1);
  const auto poured = granudamp::packing_sites(link, kSmall_m, PackingMethod::poured, 1);
  EXPECT_EQ(lattice.size(), 2651u);
  EXPECT_GE(static_cast<double>(poured.size()), 0.75 * static_cast<double>(lattice.size()));
  EXPECT_LE(poured.size(), lattice.size());
  EXPECT_GE(closest_pair_m(poured), kSmall_m * 1.005);
  EXPECT_LE(worst_excursion_m(poured, link), 0.0);
}

TEST(PouredPacking, IsABedOnTheFloorOfTheBoreAndChangesWithTheSeed) {
  const LinkSpec link;
  const auto a = granudamp::packing_sites(link, kDiameter_m, PackingMethod::poured, 1);
  const auto again = granudamp::packing_sites(link, kDiameter_m, PackingMethod::poured, 1);
  const auto b = granudamp::packing_sites(link, kDiameter_m, PackingMethod::poured, 2);
  ASSERT_EQ(a.size(), again.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i].centre_m, again[i].centre_m) << i;
  ASSERT_FALSE(b.empty());
  EXPECT_NE(a[0].centre_m, b[0].centre_m) << "another seed, another bed";
  // Settled: the lowest third of a half-full bed sits in the lowest third of the bore's
  // height, as sites are handed out lowest first (a partial fill is a bed, not a cloud).
  const double R = 0.5 * link.inner_diameter_m;
  const std::size_t third = a.size() / 6;
  EXPECT_LT(a[third].centre_m.y(), -R + (2 * R) / 3);
  for (std::size_t i = 1; i < a.size(); ++i) ASSERT_LE(a[i - 1].centre_m.y(), a[i].centre_m.y());
}

TEST(PouredPacking, FillRatioOneIsTheLatticesGranuleMass) {
  // The same fill ratio asks the same count of both generators, hence the same mass.
  granudamp::GranulesSpec g;
  g.diameter_m = kDiameter_m;
  g.material.density_kg_m3 = 11400;  // lead (docs/model.md)
  g.fill_ratio = 1.0;
  const LinkSpec link;
  const int lattice = static_cast<int>(
      granudamp::packing_sites(link, kDiameter_m, PackingMethod::lattice, 1).size());
  const int poured = static_cast<int>(
      granudamp::packing_sites(link, kDiameter_m, PackingMethod::poured, 3).size());
  g.packing = PackingMethod::poured;
  EXPECT_EQ(granudamp::requested_granule_count(g, poured), lattice);
  // 0.75 kg of lead (1.289e-3 kg a granule) fits a poured bed as it fits the lattice.
  g.fill_ratio.reset();
  g.mass_kg = 0.75;
  EXPECT_EQ(granudamp::requested_granule_count(g, poured), 582);
}

// A poured bed is not poured to check or plan a job (about 30 s at the paper's scale, once
// per job: a sweep of poured seeds stalled the submission). The check bounds it by the
// lattice's count; a request between what the pour holds and that bound is refused, with
// the field, when the job pours its bed.
TEST(PouredPacking, ACheckBoundsTheBedByTheLatticeAndTheRunRefusesWhatThePourCannotHold) {
  // The default bore, 5 cm long, 3 mm lead: a pour of a few seconds.
  const auto scene_asking = [](int count) {
    const nlohmann::json scene = {
        {"kind", "damper"},
        {"excitation", {{"acceleration_m_s2", 1.0}, {"frequency_Hz", 230}}},
        {"link", {{"length_m", 0.05}}},
        {"granules",
         {{"count", count}, {"diameter_m", 0.003}, {"packing", "poured"}, {"restitution", 0.04}}}};
    return std::get<granudamp::DamperScene>(granudamp::io::parse_scene(scene.dump()));
  };
  granudamp::DamperScene scene = scene_asking(1);
  const auto& link = scene.link;
  const int lattice =
      static_cast<int>(granudamp::packing_sites(link, 0.003, PackingMethod::lattice, 1).size());
  const int poured =
      static_cast<int>(granudamp::packing_sites(link, 0.003, PackingMethod::poured, 1).size());
  ASSERT_LT(poured, lattice) << "the pour stops short of the lattice in a 13-diameter bore";
  EXPECT_EQ(granudamp::packing_capacity(link, 0.003, PackingMethod::poured, 1), lattice);
  EXPECT_EQ(granudamp::packing_capacity(link, 0.003, PackingMethod::lattice, 7), lattice);

  auto refused_at = [](auto f) -> std::string {
    try {
      f();
    } catch (const granudamp::Error& e) {
      return e.pointer();
    }
    return "<none>";
  };
  scene = scene_asking(lattice + 1);
  std::string bound_message;
  EXPECT_EQ(refused_at([&] {
              try {
                granudamp::check_runnable(scene);
              } catch (const granudamp::Error& e) {
                bound_message = e.what();
                throw;
              }
            }),
            "/granules/count");
  // The check's refusal says its bound is the lattice's, not what a pour holds.
  EXPECT_NE(bound_message.find("that is the lattice's count"), std::string::npos) << bound_message;
  scene = scene_asking(lattice);
  EXPECT_EQ(refused_at([&] { granudamp::check_runnable(scene); }), "<none>");
  std::string message;
  EXPECT_EQ(refused_at([&] {
              try {
                granudamp::run_damper(scene, {});
              } catch (const granudamp::Error& e) {
                message = e.what();
                throw;
              }
            }),
            "/granules/count");
  // The run's refusal names what the pour really holds.
  EXPECT_NE(message.find("places at most " + std::to_string(poured) + " "), std::string::npos)
      << message;
}

}  // namespace
