// The contact laws as a family (engine/contact/laws.hpp, docs/contact-laws.md "Writing a
// law"): the linear spring-dashpot normal law, added as one file and one list entry, against
// its closed forms; the scene words of the list against the schema; the stability bound
// taken from each surface's own constants (a wall far more dissipative than the granules).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "engine/contact/laws.hpp"
#include "engine/error.hpp"
#include "engine/run_setup.hpp"
#include "engine/stability.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

using io::scene_to_json;
using testing::head_on_pair;
using testing::lead;
using testing::run_through_one_contact;
using testing::sphere_mass;

constexpr double kDiameter_m = 3e-3;
// About Hertz's secant stiffness k_n sqrt(delta) of two 3 mm lead spheres at 1e-5 m.
constexpr double kStiffness_N_per_m = 1e6;

ParticleScene linear_pair(double speed_m_s, double restitution, NormalTension tension) {
  ParticleScene s = head_on_pair(speed_m_s, restitution, tension, kDiameter_m);
  s.contact.normal_law = "linear";
  s.contact.normal_stiffness_N_per_m = kStiffness_N_per_m;
  return s;
}

// Two-body linear spring-dashpot, m* = m/2: omega = sqrt(k/m*), zeta = alpha/2 (c_n =
// alpha sqrt(m* k)), damped frequency omega sqrt(1 - zeta^2); with tension allowed the
// overlap closes after exactly half a damped period, e = exp(-pi zeta / sqrt(1 - zeta^2)).
double linear_omega() {
  return std::sqrt(kStiffness_N_per_m / (sphere_mass(kDiameter_m, lead().density_kg_m3) / 2));
}

// Undamped: the half period, the peak overlap v/omega and force k v/omega, exact for the
// law; the only error is the time step's (200 steps a contact: 0.5 %, as for Hertz's).
TEST(LinearSpring, ElasticImpactMatchesTheHarmonicClosedForm) {
  for (double speed : {0.01, 0.1, 1.0}) {
    ParticleScene s = linear_pair(speed, 1.0, NormalTension::allow);
    const double omega = linear_omega();
    const double duration = std::numbers::pi / omega;
    run_through_one_contact(s, speed, duration);
    s.numerics.time_step_s = duration / 200;
    const ParticleResult r = run_particles(s);
    ASSERT_EQ(r.contacts.size(), 1u) << "speed " << speed;
    const ContactEvent& c = r.contacts[0];
    EXPECT_TRUE(c.ended);
    EXPECT_NEAR(c.duration_s / duration, 1.0, 0.005) << "speed " << speed;
    EXPECT_NEAR(c.peak_overlap_m / (speed / omega), 1.0, 0.005) << "speed " << speed;
    EXPECT_NEAR(c.peak_normal_force_N / (kStiffness_N_per_m * speed / omega), 1.0, 0.005);
    // The impact the time step is built on is the same closed form.
    const Impact law = LinearSpring::impact({kStiffness_N_per_m},
                                            kDiameter_m / 4,
                                            sphere_mass(kDiameter_m, lead().density_kg_m3) / 2,
                                            speed);
    EXPECT_DOUBLE_EQ(law.duration_s, duration);
  }
}

// The restitution map of restitution.cpp with the law's exponent (p = 1) against the
// closed form alpha = 2 zeta, zeta = ln(1/e) / sqrt(pi^2 + ln^2 e) (tension allowed; the
// map integrates the dimensionless impact by RK4 at 1e-4 and ends the contact at a step
// of 1e-12: measured 1e-13, so 1e-10 leaves room for rounding of other compilers).
TEST(LinearSpring, RestitutionMapMatchesTheClosedForm) {
  for (double e : {0.04, 0.3, 0.7, 0.95}) {
    const double zeta = std::log(1 / e) / std::sqrt(std::numbers::pi * std::numbers::pi +
                                                    std::log(e) * std::log(e));
    EXPECT_NEAR(alpha_for_restitution(e, NormalTension::allow, LinearSpring::exponent) / (2 * zeta),
                1.0, 1e-10)
        << e;
  }
  // Clipped, the attractive end of the dashpot's force is cut, which would have slowed the
  // separation: the same alpha gives a larger e, so e needs a larger alpha.
  EXPECT_GT(alpha_for_restitution(0.3, NormalTension::clip, 1.0),
            alpha_for_restitution(0.3, NormalTension::allow, 1.0));
  // Overdamped (zeta = alpha/2 >= 1) the overlap creeps back without separating: e = 0.
  EXPECT_EQ(restitution_for_alpha(2.5, NormalTension::allow, 1.0), 0.0);
}

// The DEM impact with the requested restitution: the separation speed is e times the
// approach speed at every speed (the linear law's e does not depend on it), and with
// tension allowed the contact lasts half a damped period (1 %: the contact model's
// tolerance for restitution, docs/model.md).
TEST(LinearSpring, DampedImpactHonoursRestitutionAndTheDampedPeriod) {
  for (NormalTension tension : {NormalTension::allow, NormalTension::clip}) {
    for (double e : {0.1, 0.5, 0.9}) {
      for (double speed : {1e-2, 1.0}) {
        ParticleScene s = linear_pair(speed, e, tension);
        const double duration = std::numbers::pi / linear_omega();
        run_through_one_contact(s, speed, 5 * duration);
        s.numerics.time_step_s = duration / 200;
        const ParticleResult r = run_particles(s);
        const double separation =
            r.particles[1].velocity_m_s.x() - r.particles[0].velocity_m_s.x();
        EXPECT_NEAR(separation / speed, e, 0.01 * e) << "e " << e << " speed " << speed;
        if (tension == NormalTension::allow) {
          const double zeta = restitution_alpha(e, s.contact) / 2;
          ASSERT_EQ(r.contacts.size(), 1u);
          EXPECT_NEAR(r.contacts[0].duration_s * linear_omega() * std::sqrt(1 - zeta * zeta) /
                          std::numbers::pi,
                      1.0, 0.01)
              << "e " << e;
        }
      }
    }
  }
}

// The law's stability bound: undamped leapfrog is stable below dt = 2/omega, so the
// automatic step's bound for an elastic linear pair is 2/omega at the pair's m* (the
// pair binds: no wall), whatever the speed.
TEST(LinearSpring, StabilityBoundIsTheHarmonicOne) {
  const ParticleScene s = linear_pair(0.1, 1.0, NormalTension::allow);
  const TimeStepBounds b = time_step_bounds(s);
  EXPECT_NEAR(b.stability_bound_s * linear_omega() / 2, 1.0, 1e-12);
}

// A scene names the law by its scene word; the schema's words are the list's, in order.
TEST(ContactLaws, SchemaNamesEveryNormalLawOfTheList) {
  std::ifstream in(std::filesystem::path(GRANUDAMP_SOURCE_DIR) / "schemas" / "scene.schema.json");
  const nlohmann::json schema = nlohmann::json::parse(in);
  const nlohmann::json& words =
      schema["definitions"]["contact"]["properties"]["normal_law"]["enum"];
  const auto list = scene_words(NormalLaws{});
  ASSERT_EQ(words.size(), list.size());
  for (std::size_t i = 0; i < list.size(); ++i) EXPECT_EQ(words[i], std::string(list[i]));
}

// The quick scene with overrides, as `granudamp run --set` gives them.
Scene quick_with(std::initializer_list<const char*> assignments) {
  std::vector<io::Override> sets;
  for (const char* a : assignments) sets.push_back(io::parse_override(a));
  return io::load_scene(std::filesystem::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" /
                            "quick.json",
                        sets);
}

// The Error loading the quick scene with `assignments` throws; fails the test if none.
Error load_error(std::initializer_list<const char*> assignments) {
  try {
    quick_with(assignments);
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "loading did not fail";
  return Error("", "");
}

TEST(ContactLaws, LinearLawWithoutItsStiffnessIsRefusedNamingTheField) {
  const Error missing = load_error({"contact.normal_law=linear"});
  EXPECT_EQ(missing.pointer(), "/contact/normal_stiffness_N_per_m");
  EXPECT_NE(std::string(missing.what()).find("N/m"), std::string::npos) << missing.what();
  const Error stray = load_error({"contact.normal_stiffness_N_per_m=1e6"});
  EXPECT_EQ(stray.pointer(), "/contact/normal_stiffness_N_per_m");
  EXPECT_NE(std::string(stray.what()).find("linear"), std::string::npos) << stray.what();
  const Error unknown = load_error({"contact.normal_law=cubic"});
  EXPECT_EQ(unknown.pointer(), "/contact/normal_law");
  EXPECT_NE(std::string(unknown.what()).find("hertz"), std::string::npos) << unknown.what();
}

// "hertz" named is the default: the same canonical scene (so the same job identity) as a
// scene that leaves the law out; the linear law's fields are kept.
TEST(ContactLaws, HertzNamedHasTheIdentityOfTheDefault) {
  const nlohmann::json named = scene_to_json(quick_with({"contact.normal_law=hertz"}));
  const nlohmann::json plain = scene_to_json(quick_with({}));
  EXPECT_EQ(named, plain);
  EXPECT_FALSE(plain["contact"].contains("normal_law"));
  const nlohmann::json linear = scene_to_json(
      quick_with({"contact.normal_law=linear", "contact.normal_stiffness_N_per_m=1e6"}));
  EXPECT_EQ(linear["contact"]["normal_law"], "linear");
  EXPECT_EQ(linear["contact"]["normal_stiffness_N_per_m"], 1e6);
}

// Walls are contacts of the same laws with their own constants: a wall restitution of 0.01
// against granules of 0.9 must lower the bound (a heavily damped mode has a smaller step
// limit, engine/stability.hpp), where before the bound took the granules' alpha for every
// contact. A damper scene, and a particle scene whose pairs table sets the wall's.
TEST(ContactLaws, AWallFarMoreDampedThanTheGranulesSetsTheBoundFromItsOwnDamping) {
  DamperScene s = testing::small_damper(20);
  s.granules.material = lead(0.9, 0.3);
  s.numerics.expected_max_speed_m_s = 0.5;
  const double granules_only = time_step_bounds(s).stability_bound_s;
  s.wall.restitution = 0.01;
  const double damped_wall = time_step_bounds(s).stability_bound_s;
  EXPECT_LT(damped_wall, 0.9 * granules_only);

  // One sphere on a plane, its only contact the wall's: the bound is the closed form of the
  // normal mode at the peak overlap with the wall's alpha (friction off, so no tangential
  // mode; tolerance: rounding).
  ParticleScene p = testing::sphere_on_wall(0.1, 0, 0.9, 0.0);
  p.numerics.expected_max_speed_m_s = 0.1;
  PairSpec wall_pair;
  wall_pair.a = "lead";
  wall_pair.b = "steel";
  wall_pair.restitution = 0.01;
  p.pairs = {wall_pair};
  const double r = kDiameter_m / 2, m = sphere_mass(kDiameter_m, lead().density_kg_m3);
  const PairConstants pw = particle_pair_constants(p, "lead", "steel");
  ASSERT_NEAR(pw.alpha, alpha_for_restitution(0.01, p.contact.normal_tension), 1e-12);
  const Impact impact = hertz_impact(pw.E_star_Pa, r, m, 0.1);
  const double omega =
      std::sqrt(1.5 * Hertz::stiffness(pw.E_star_Pa, std::sqrt(r)) * std::sqrt(impact.peak_overlap_m) / m);
  const double expected = normal_mode_step_limit_s(omega, pw.alpha / (2 * std::sqrt(1.5)));
  EXPECT_NEAR(time_step_bounds(p).stability_bound_s / expected, 1.0, 1e-12);
}

}  // namespace
}  // namespace granudamp
