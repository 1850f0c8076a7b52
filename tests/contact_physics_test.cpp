// Two-body impacts against closed forms (docs/model.md "Contacts"; Johnson, Contact Mechanics).
#include <gtest/gtest.h>

#include <cmath>

#include "engine/stepper.hpp"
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
// conventions of the normal force (docs/model.md: e must be honoured to within 1 %). The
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

// docs/model.md: with tension allowed, alpha = sqrt(5) ln(1/e) / sqrt(ln^2 e + pi^2) is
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

// A granule's impact on the bore: a sphere inside a cylinder is curved in one direction
// only, so Hertz's non-conformal contact (docs/contact-laws.md "The bore") gives
// R* = sqrt(r * r R / (R - r)) / F2^3. A 6 mm lead sphere in a 20 mm bore, elastic, moving
// radially at 0.1 m/s: peak overlap, peak force and duration against Johnson's closed
// form with that R* to 0.5 % (the tolerance for the plane); the spherical-cavity
// radius 1/(1/r - 1/R) would be 8.8 % stiffer (peak force about 3 % higher), well outside it.
TEST(HertzImpact, GranuleOnTheBoreMatchesTheNonConformalClosedForm) {
  const double d = 6e-3, r = d / 2, bore_radius = 10e-3, speed = 0.1;
  World w;
  w.effects = {false, false, false, false};
  w.contact.normal_tension = NormalTension::allow;
  w.track_events = true;
  const PairConstants pair =
      make_pair_constants(lead().youngs_modulus_Pa, lead().poisson_ratio, steel().youngs_modulus_Pa,
                          steel().poisson_ratio, 0, 0, 0);
  w.pair = {pair};
  w.wall_pair = {pair};
  Wall bore;
  bore.shape = WallShape::cylinder_inside;
  bore.normal = Vec3::UnitZ();
  bore.radius_m = bore_radius;
  bore.name = "wall";
  w.walls = {bore};
  const double gap = 1e-3 * d;
  w.add_particle(Vec3(bore_radius - r - gap, 0, 0), Vec3(speed, 0, 0), Vec3::Zero(), r,
                 lead().density_kg_m3, 0);
  w.skin_m = 0.1 * d;
  w.finalise();
  const double m = sphere_mass(d, lead().density_kg_m3);
  const double R_star = wall_contact_radius_m(bore, r);
  const double around = r * bore_radius / (bore_radius - r);
  EXPECT_NEAR(R_star / std::sqrt(r * around), 1.0, 0.02) << "F2 is a correction of about 1 %";
  const HertzImpact theory = hertz_impact(pair.E_star_Pa, R_star, m, speed);
  const HertzImpact cavity = hertz_impact(pair.E_star_Pa, around, m, speed);
  ASSERT_GT(cavity.peak_force_N / theory.peak_force_N, 1.02);
  LinkOscillator no_link;
  const double dt = theory.duration_s / 1000;
  Stepper stepper(w, no_link, IntegratorKind::velocity_verlet, dt);
  stepper.initialise();
  const long steps = std::lround((gap / speed + 2 * theory.duration_s) / dt);
  for (long k = 0; k < steps; ++k) stepper.step();
  ASSERT_EQ(w.events.size(), 1u);
  const ContactEvent& c = w.events[0];
  EXPECT_TRUE(c.ended);
  EXPECT_NEAR(c.peak_overlap_m / theory.peak_overlap_m, 1.0, 0.005);
  EXPECT_NEAR(c.peak_normal_force_N / theory.peak_force_N, 1.0, 0.005);
  EXPECT_NEAR(c.duration_s / theory.duration_s, 1.0, 0.005);
  EXPECT_NEAR(w.velocity_m_s[0].x(), -speed, 0.005 * speed);
}

// Rolling resistance: a sphere rolling without slip on a plane under a constant resisting
// torque M = mu_r r m g decelerates at (5/7) mu_r g (rigid body, I = (2/5) m r^2 about the
// centre, m r^2 + I about the contact point), so it stops after t = 7 v0 / (5 mu_r g) at
// s = 7 v0^2 / (10 mu_r g). Tolerance 1 %: the contact's compliance and the last steps'
// regularisation shift the stop by far less. After the stop the spin does not chatter: it
// stays below a thousandth of the one-step spin change M dt / I the unregularised
// constant torque reverses every step.
TEST(RollingResistance, SphereRollingOnAPlaneStopsAtTheClosedFormDistance) {
  const double mu_r = 0.05, v0 = 0.01, d = 3e-3, r = d / 2, g = 9.81;
  ParticleScene s;
  Material m = lead(0.5, 0.5);
  m.rolling_friction = mu_r;
  Material wall = steel(0.5, 0.5);
  wall.rolling_friction = mu_r;
  s.materials["lead"] = m;
  s.materials["steel"] = wall;
  s.effects = {true, true, true, true};
  const double mass = sphere_mass(d, m.density_kg_m3);
  const double k_n = 4.0 / 3.0 * e_star(m, wall) * std::sqrt(r);
  const double delta0 = std::pow(mass * g / k_n, 2.0 / 3.0);
  // Rolling along +x on the plane y = 0 (gravity -y): omega_z = -v0 / r.
  s.particles = {
      ParticleSpec{"lead", d, Vec3(0, r - delta0, 0), Vec3(v0, 0, 0), Vec3(0, 0, -v0 / r)}};
  s.walls = {PlaneWallSpec{Vec3::Zero(), Vec3::UnitY(), "steel"}};
  const double t_stop = 7 * v0 / (5 * mu_r * g);
  s.numerics.duration_s = 1.5 * t_stop;
  const ParticleResult res = run_particles(s);
  const double distance = 7 * v0 * v0 / (10 * mu_r * g);
  EXPECT_NEAR(res.particles[0].position_m.x() / distance, 1.0, 0.01);
  const double chatter = mu_r * r * mass * g * res.stats.time_step_s * 2.5 / (mass * r * r);
  EXPECT_LT(res.particles[0].angular_velocity_rad_s.norm(), 1e-3 * chatter);
  EXPECT_LT(res.particles[0].velocity_m_s.norm(), 1e-3 * chatter * r);
  // What the torque took is the kinetic energy the sphere had (within the same 1 %).
  const double kinetic0 = 0.5 * mass * v0 * v0 + 0.5 * 0.4 * mass * r * r * (v0 / r) * (v0 / r);
  EXPECT_NEAR(res.energy.dissipated_rolling_J / kinetic0, 1.0, 0.01);
}

}  // namespace
}  // namespace granudamp
