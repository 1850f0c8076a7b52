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

// A pressed bed (docs/model.md "A pressed bed"): a short rod of 3 mm lead, so that each
// settling takes seconds. The scene is otherwise the paper's granules.
granudamp::DamperScene pressed_scene(const nlohmann::json& granules, double settle_max_s = 0.03) {
  nlohmann::json g = {{"diameter_m", 0.003}, {"restitution", 0.04}, {"packing", "pressed"}};
  g.update(granules);
  const nlohmann::json scene = {
      {"kind", "damper"},
      {"excitation", {{"acceleration_m_s2", 1.0}, {"frequency_Hz", 230}}},
      {"link", {{"length_m", 0.02}}},
      {"granules", g},
      {"numerics", {{"time_step_s", 2e-7}, {"settle_max_s", settle_max_s}}}};
  return std::get<granudamp::DamperScene>(granudamp::io::parse_scene(scene.dump()));
}

// Granule volume over the bore's volume up to the cap, counted by hand.
double hand_solid_fraction(int count, double diameter_m, const LinkSpec& link, double cap_z_m) {
  const double granule_m3 = std::numbers::pi * std::pow(diameter_m, 3) / 6;
  const double R = 0.5 * link.inner_diameter_m;
  return count * granule_m3 / (std::numbers::pi * R * R * cap_z_m);
}

std::string refusal_pointer(const granudamp::DamperScene& scene, std::string* message = nullptr) {
  try {
    granudamp::settle_damper(scene);
  } catch (const granudamp::Error& e) {
    if (message != nullptr) *message = e.what();
    return e.pointer();
  }
  return "<none>";
}

TEST(PressedPacking, AtTheLatticesCountWithoutPreloadIsTheLatticeBedItself) {
  // Nothing to press: the cap is home at once, so the bed is the lattice's to the bit.
  const granudamp::DamperScene pressed = pressed_scene({{"fill_ratio", 1.0}});
  granudamp::DamperScene lattice = pressed;
  lattice.granules.packing = PackingMethod::lattice;
  const granudamp::SettledBed a = granudamp::settle_damper(pressed);
  const granudamp::SettledBed b = granudamp::settle_damper(lattice);
  ASSERT_EQ(a.position_m.size(), b.position_m.size());
  for (std::size_t i = 0; i < a.position_m.size(); ++i) EXPECT_EQ(a.position_m[i], b.position_m[i]);
  EXPECT_EQ(a.settle.ceiling_z_m, 0.02);
  EXPECT_EQ(a.settle.source, "pressed");
  // The report against a hand count (1e-12: the same sum in another order).
  EXPECT_NEAR(a.settle.solid_fraction,
              hand_solid_fraction(static_cast<int>(a.radius_m.size()), 0.003, pressed.link, 0.02),
              1e-12);
  EXPECT_EQ(a.settle.solid_fraction, b.settle.solid_fraction);
  // The coordination number against touching pairs counted over all pairs (1e-12: a count
  // over the same positions, divided alike).
  long touching = 0;
  for (std::size_t i = 0; i < a.position_m.size(); ++i)
    for (std::size_t j = i + 1; j < a.position_m.size(); ++j)
      touching += (a.position_m[i] - a.position_m[j]).squaredNorm() <
                  (a.radius_m[i] + a.radius_m[j]) * (a.radius_m[i] + a.radius_m[j]);
  ASSERT_GT(touching, 0) << "a settled bed rests on itself";
  EXPECT_NEAR(a.settle.coordination_number,
              2.0 * static_cast<double>(touching) / static_cast<double>(a.position_m.size()), 1e-12);
}

TEST(PressedPacking, PressesMoreGranulesThanTheLatticeHoldsHomeAndTheSameSeedGivesTheSameBed) {
  const LinkSpec link = pressed_scene({{"fill_ratio", 1.0}}).link;
  const int lattice = granudamp::packing_capacity(link, 0.003, PackingMethod::lattice, 1);
  // 3 % more than the lattice, which has 1 % gaps: the FCC at contact holds 3.0 % more.
  const int count = static_cast<int>(std::lround(1.03 * lattice));
  const granudamp::DamperScene scene = pressed_scene({{"count", count}});
  EXPECT_EQ(granudamp::requested_granule_count(scene), count);
  const granudamp::PressedColumn column = granudamp::pressed_column(link, 0.003, count);
  ASSERT_EQ(static_cast<int>(column.spheres.size()), count);
  EXPECT_GT(column.column_length_m, link.length_m) << "the rod's lattice does not hold them";
  const granudamp::SettledBed bed = granudamp::settle_damper(scene);
  ASSERT_EQ(static_cast<int>(bed.radius_m.size()), count);
  EXPECT_EQ(bed.settle.ceiling_z_m, link.length_m) << "pressed home, no further";
  EXPECT_NEAR(bed.settle.solid_fraction, hand_solid_fraction(count, 0.003, link, link.length_m),
              1e-12);
  EXPECT_LE(bed.settle.largest_overlap_fraction, 0.01) << "the press's limit";
  for (const auto& x : bed.position_m) {
    EXPECT_LE(x.z(), link.length_m);
    EXPECT_GE(x.z(), 0.0);
  }
  // The same scene (and seed) presses the same bed, bit for bit.
  const granudamp::SettledBed again = granudamp::settle_damper(scene);
  for (std::size_t i = 0; i < bed.position_m.size(); ++i) {
    ASSERT_EQ(bed.position_m[i], again.position_m[i]) << "granule " << i;
  }
  EXPECT_EQ(bed.settle.floor_force_N, again.settle.floor_force_N);
}

TEST(PressedPacking, RefusesWhatNoPressCanBuildNamingTheFieldAndTheLimit) {
  const LinkSpec link = pressed_scene({{"fill_ratio", 1.0}}).link;
  const int lattice = granudamp::packing_capacity(link, 0.003, PackingMethod::lattice, 1);
  std::string message;
  // Fewer than fill the rod: a press needs a full rod.
  EXPECT_EQ(refusal_pointer(pressed_scene({{"count", lattice - 1}}), &message), "/granules/count");
  EXPECT_NE(message.find("at least the lattice's " + std::to_string(lattice)), std::string::npos)
      << message;
  // Above Kepler's bound, pi/sqrt(18) of the bore: refused before any step.
  const int densest = granudamp::densest_granule_count(link, 0.003);
  EXPECT_NEAR(densest,
              std::numbers::pi / std::sqrt(18.0) * 0.02 * 0.25 * std::numbers::pi * 0.04 * 0.04 /
                  (std::numbers::pi * 0.003 * 0.003 * 0.003 / 6),
              1.0);
  EXPECT_EQ(refusal_pointer(pressed_scene({{"count", densest + 1}}), &message), "/granules/count");
  EXPECT_NE(message.find("pi/sqrt(18)"), std::string::npos) << message;
  // A preload is a press: refused on any other packing.
  granudamp::DamperScene lattice_with_preload = pressed_scene({{"fill_ratio", 1.0}, {"end_cap_preload_N", 5.0}});
  lattice_with_preload.granules.packing = PackingMethod::lattice;
  EXPECT_EQ(refusal_pointer(lattice_with_preload, &message), "/granules/end_cap_preload_N");
  EXPECT_NE(message.find("only packing \"pressed\""), std::string::npos) << message;
  // 15 % above the lattice, 0.72 of the bore, is below Kepler's bound but above what the
  // wall lets a bed of 13 diameters reach: the press stops where an overlap passes 1 % of
  // the diameter and names about how many the rod holds at that limit.
  const int too_many = static_cast<int>(std::lround(1.15 * lattice));
  ASSERT_LT(too_many, densest);
  EXPECT_EQ(refusal_pointer(pressed_scene({{"count", too_many}}), &message), "/granules/count");
  EXPECT_NE(message.find("the press's limit is 1 %"), std::string::npos) << message;
  EXPECT_NE(message.find("at most about"), std::string::npos) << message;
}

TEST(PressedPacking, APreloadIsPressedInAndHeldByTheBoltedCap) {
  // A 1 cm rod of 3 mm lead jams within a fraction of a millimetre past home.
  granudamp::DamperScene scene = pressed_scene({{"fill_ratio", 1.0}, {"end_cap_preload_N", 5.0}});
  scene.link.length_m = 0.01;
  const granudamp::SettledBed bed = granudamp::settle_damper(scene);
  EXPECT_TRUE(bed.settle.end_cap_held);
  EXPECT_LT(bed.settle.ceiling_z_m, scene.link.length_m) << "pressed past home";
  // Bolted with its averaged force within the servo's 5 % of the preload.
  EXPECT_NEAR(bed.settle.press_force_N, 5.0, 0.05 * 5.0);
  // The bed it leaves pushes on the cap (what it keeps at rest is the report's).
  EXPECT_GT(bed.settle.ceiling_force_N, 0.0);
  EXPECT_NEAR(bed.settle.solid_fraction,
              hand_solid_fraction(static_cast<int>(bed.radius_m.size()), 0.003, scene.link,
                                  bed.settle.ceiling_z_m),
              1e-12);
}

}  // namespace
