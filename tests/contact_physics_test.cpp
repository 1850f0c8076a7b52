// Two-body impacts against closed forms (MODEL.md "Contacts"; Johnson, Contact Mechanics).
#include <gtest/gtest.h>

#include <cmath>

#include "engine/world.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

using testing::head_on_pair;
using testing::lead;
using testing::run_through_one_contact;
using testing::sphere_mass;
using testing::sphere_on_wall;
using testing::steel;

double e_star(const Material& a, const Material& b) {
  return 1.0 / ((1 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus_Pa +
                (1 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus_Pa);
}

// Hertz elastic impact: the closed form is exact for the undamped law, so the only
// error is time discretisation; 0.5 % is the tolerance.
TEST(HertzImpact, SphereSphereMatchesClosedForm) {
  for (double speed : {0.01, 0.1, 1.0}) {
    ParticleScene s = head_on_pair(speed, 1.0, NormalTension::allow);
    const double d = 3e-3, m = sphere_mass(d, lead().density_kg_m3);
    const HertzImpact theory = hertz_impact(e_star(lead(), lead()), d / 4, m / 2, speed);
    run_through_one_contact(s, speed, theory.duration_s);
    const ParticleResult r = run_particles(s);
    ASSERT_EQ(r.contacts.size(), 1u) << "speed " << speed;
    const ContactEvent& c = r.contacts[0];
    EXPECT_TRUE(c.ended);
    EXPECT_NEAR(c.peak_overlap_m / theory.peak_overlap_m, 1.0, 0.005) << "speed " << speed;
    EXPECT_NEAR(c.peak_normal_force_N / theory.peak_force_N, 1.0, 0.005) << "speed " << speed;
    EXPECT_NEAR(c.duration_s / theory.duration_s, 1.0, 0.005) << "speed " << speed;
    // Elastic: the spheres leave with their approach speed (to the same tolerance).
    EXPECT_NEAR(r.particles[1].velocity_m_s.x() - r.particles[0].velocity_m_s.x(), speed,
                0.005 * speed);
  }
}

TEST(HertzImpact, SphereWallMatchesClosedForm) {
  for (double speed : {0.01, 0.1, 1.0}) {
    ParticleScene s = sphere_on_wall(speed, 0, 1.0, 0.0);
    const double d = 3e-3, m = sphere_mass(d, lead().density_kg_m3);
    const HertzImpact theory = hertz_impact(e_star(lead(), steel()), d / 2, m, speed);
    run_through_one_contact(s, speed, theory.duration_s);
    const ParticleResult r = run_particles(s);
    ASSERT_EQ(r.contacts.size(), 1u);
    const ContactEvent& c = r.contacts[0];
    EXPECT_EQ(c.wall, 0);
    EXPECT_NEAR(c.peak_overlap_m / theory.peak_overlap_m, 1.0, 0.005) << "speed " << speed;
    EXPECT_NEAR(c.peak_normal_force_N / theory.peak_force_N, 1.0, 0.005) << "speed " << speed;
    EXPECT_NEAR(c.duration_s / theory.duration_s, 1.0, 0.005) << "speed " << speed;
  }
}

// The requested restitution is what a head-on impact produces, at any speed, for both
// conventions of the normal force (MODEL.md: e must be honoured to within 1 %). The
// step resolves the (elastic) contact time with 200 steps: at e = 0.04 with the force
// clipped, 50 steps leave errors up to 3 % that depend on where the contact starts
// within a step (docs/numerics.md gives the measured table).
struct RestitutionCase {
  double e;
  NormalTension tension;
};
class Restitution : public ::testing::TestWithParam<RestitutionCase> {};

TEST_P(Restitution, HonouredAtEverySpeed) {
  const auto [e, tension] = GetParam();
  for (double speed : {1e-3, 1e-2, 0.1, 1.0}) {
    ParticleScene s = head_on_pair(speed, e, tension);
    const double d = 3e-3, m = sphere_mass(d, lead().density_kg_m3);
    const HertzImpact elastic = hertz_impact(e_star(lead(), lead()), d / 4, m / 2, speed);
    run_through_one_contact(s, speed, 5 * elastic.duration_s);
    s.numerics.time_step_s = elastic.duration_s / 200;
    const ParticleResult r = run_particles(s);
    const double separation = r.particles[1].velocity_m_s.x() - r.particles[0].velocity_m_s.x();
    EXPECT_NEAR(separation / speed, e, 0.01 * e) << "speed " << speed << " m/s";
  }
}

INSTANTIATE_TEST_SUITE_P(
    RequestedRange, Restitution,
    ::testing::Values(RestitutionCase{0.04, NormalTension::allow},
                      RestitutionCase{0.2, NormalTension::allow},
                      RestitutionCase{0.5, NormalTension::allow},
                      RestitutionCase{0.8, NormalTension::allow},
                      RestitutionCase{0.95, NormalTension::allow},
                      RestitutionCase{0.04, NormalTension::clip},
                      RestitutionCase{0.2, NormalTension::clip},
                      RestitutionCase{0.5, NormalTension::clip},
                      RestitutionCase{0.8, NormalTension::clip},
                      RestitutionCase{0.95, NormalTension::clip}));

// Hard cases: e = 0.01 and 0.99 at the automatic step stay stable and physical (a
// separation speed between 0 and the approach speed, within 10 % of the request: the
// automatic step resolves a 1 m/s contact with 50 steps, not 200).
TEST(Restitution, ExtremesStayStableAtAutomaticStep) {
  for (auto tension : {NormalTension::allow, NormalTension::clip}) {
    for (double e : {0.01, 0.99}) {
      for (double speed : {1e-3, 1.0}) {
        ParticleScene s = head_on_pair(speed, e, tension);
        const double d = 3e-3, m = sphere_mass(d, lead().density_kg_m3);
        const HertzImpact elastic = hertz_impact(e_star(lead(), lead()), d / 4, m / 2, speed);
        run_through_one_contact(s, speed, 5 * elastic.duration_s);
        const ParticleResult r = run_particles(s);
        const double ratio = (r.particles[1].velocity_m_s.x() - r.particles[0].velocity_m_s.x()) / speed;
        EXPECT_GT(ratio, 0.0);
        EXPECT_LT(ratio, 1.0);
        EXPECT_NEAR(ratio, e, 0.1 * e) << "e " << e << " speed " << speed;
      }
    }
  }
}

// MODEL.md: with tension allowed, alpha = sqrt(5) ln(1/e) / sqrt(ln^2 e + pi^2) is
// exact; clipped, e = 0.04 needs alpha of about 4.98, and the allow-alpha gives 0.205.
TEST(RestitutionMap, MatchesModelFigures) {
  for (double e : {0.04, 0.3, 0.7}) {
    const double closed = std::sqrt(5.0) * std::log(1 / e) / std::sqrt(std::log(e) * std::log(e) + M_PI * M_PI);
    EXPECT_NEAR(alpha_for_restitution(e, NormalTension::allow), closed, 0.01 * closed) << e;
  }
  const double allow_alpha = alpha_for_restitution(0.04, NormalTension::allow);
  EXPECT_NEAR(restitution_for_alpha(allow_alpha, NormalTension::clip), 0.205, 0.005);
  EXPECT_NEAR(alpha_for_restitution(0.04, NormalTension::clip), 4.98, 0.05);
}

// Oblique impact in gross sliding: the centre's tangential velocity drops by
// mu (1 + e) v_n, so v_t' / v_t = 1 - mu (1 + e) / tan(theta) (rigid-body impulse
// theory; gross sliding needs tan(theta) > 7/2 mu (1 + e) for a solid sphere).
TEST(ObliqueImpact, GrossSlidingTangentialRestitution) {
  const double e = 0.5, mu = 0.3;
  for (double tan_theta : {2.5, 5.0, 10.0}) {
    const double vn = 0.1, vt = vn * tan_theta;
    ParticleScene s = sphere_on_wall(vn, vt, e, mu);
    const double d = 3e-3, m = sphere_mass(d, lead().density_kg_m3);
    const HertzImpact elastic = hertz_impact(e_star(lead(), steel()), d / 2, m, vn);
    run_through_one_contact(s, vn, elastic.duration_s);
    const ParticleResult r = run_particles(s);
    const double expected = 1 - mu * (1 + e) / tan_theta;
    EXPECT_NEAR(r.particles[0].velocity_m_s.x() / vt, expected, 0.01 * expected)
        << "tan(theta) " << tan_theta;
    EXPECT_NEAR(r.particles[0].velocity_m_s.z() / vn, e, 0.01 * e);
  }
}

}  // namespace
}  // namespace granudamp
