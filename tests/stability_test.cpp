// The stability bound of the explicit update as implemented (damping with the predicted
// velocity; engine/stability.hpp, docs/numerics.md "Stability bound"): a single undriven
// mode run at 0.95x its bound stays bounded and at 1.05x grows, for both integrators, so
// the bound is the true one within 5 %.
#include "engine/stability.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "engine/error.hpp"
#include "engine/stepper.hpp"
#include "engine/world.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

using testing::lead;
using testing::steel;

constexpr double kDiameter_m = 3e-3;
constexpr double kGravity_m_s2 = 9.81;

const IntegratorKind kIntegrators[] = {IntegratorKind::velocity_verlet,
                                       IntegratorKind::symplectic_euler};

// A lead sphere resting under gravity on a steel plane z = 0, at its static overlap.
struct RestingContact {
  double alpha = 0, friction = 0;
  bool rotation = false;
  double r_m = kDiameter_m / 2;
  double mass_kg = testing::sphere_mass(kDiameter_m, lead().density_kg_m3);
  PairConstants pair() const {
    return make_pair_constants(lead().youngs_modulus_Pa, lead().poisson_ratio,
                               steel().youngs_modulus_Pa, steel().poisson_ratio, alpha, friction,
                               0);
  }
  double k_n() const { return 4.0 / 3.0 * pair().E_star_Pa * std::sqrt(r_m); }
  double static_overlap_m() const { return std::pow(mass_kg * kGravity_m_s2 / k_n(), 2.0 / 3.0); }
  // Linearised normal mode at the static overlap: k = 1.5 k_n sqrt(delta); the Tsuji
  // dashpot alpha sqrt(m k_n) delta^(1/4) gives zeta = alpha / (2 sqrt(1.5)).
  double normal_bound_s() const {
    const double omega = std::sqrt(1.5 * k_n() * std::sqrt(static_overlap_m()) / mass_kg);
    return normal_mode_step_limit_s(omega, alpha / (2 * std::sqrt(1.5)));
  }
  // Tangential: k_t = 8 G* sqrt(R delta); the contact point moves (1 + m r^2 / I) = 3.5
  // times as far per impulse as the centre when the sphere can spin; zeta = alpha sqrt(kappa)/2.
  double tangential_bound_s() const {
    const double kappa = rotation ? 3.5 : 1.0;
    const double k_t = 8.0 * pair().G_star_Pa * std::sqrt(r_m * static_overlap_m());
    return tangential_mode_step_limit_s(std::sqrt(kappa * k_t / mass_kg),
                                        alpha * std::sqrt(kappa) / 2);
  }
  double bound_s() const {
    return friction > 0 ? std::min(normal_bound_s(), tangential_bound_s()) : normal_bound_s();
  }
};

// The largest excursion of a mode over the first and over the last quarter of a run,
// relative to the perturbation that started it.
struct Excursion {
  double early = 0, late = 0;
  // Bounded: no growth from the first quarter to the last (a neutrally stable mode near
  // its limit keeps its discrete orbit, which can reach several times the start).
  bool bounded() const { return late < 1.1 * std::max(early, 1.0); }
  // Grown: the last quarter at least ten times the start (at 1.05x the spectral radius
  // is at least 1.067 per step, docs/numerics.md; a strongly damped normal mode grows
  // until its force is clipped, some forty times the start here).
  bool grown() const { return late > 10.0; }
};
constexpr long kSteps = 4000;
constexpr double kBlowUp = 1e6;

// Tracks a mode's excursion over a run of kSteps; a blow-up counts as growth.
class ExcursionTracker {
 public:
  explicit ExcursionTracker(double reference) : reference_(reference) {}
  // Returns false once the excursion is past all doubt (or not finite).
  bool add(long k, double excursion) {
    const double x = excursion / reference_;
    if (k < kSteps / 4) e_.early = std::max(e_.early, x);
    if (k >= kSteps * 3 / 4) e_.late = std::max(e_.late, x);
    if (!std::isfinite(x) || x > kBlowUp) {
      e_.late = kBlowUp;
      return false;
    }
    return true;
  }
  void blew_up() { e_.late = kBlowUp; }
  const Excursion& result() const { return e_; }

 private:
  double reference_;
  Excursion e_;
};

// Runs the resting contact perturbed normally (1e-3 of its static overlap) or
// tangentially (a speed that moves the contact point that far in one step) and tracks
// the normal (or tangential) excursion; the engine's overlap check tripping counts as
// growth.
Excursion growth(const RestingContact& c, IntegratorKind kind, double dt_s, bool tangential) {
  World w;
  w.effects = {true, c.friction > 0, c.rotation, false};
  w.contact.normal_tension = NormalTension::clip;
  w.gravity_m_s2 = Vec3(0, 0, -kGravity_m_s2);
  w.pair = {c.pair()};
  w.wall_pair = {c.pair()};
  Wall plane;
  plane.name = "floor";
  w.walls = {plane};
  const double delta0 = c.static_overlap_m();
  const double normal_offset = tangential ? 0.0 : 1e-3 * delta0;
  const double tangential_speed = tangential ? 1e-3 * delta0 / dt_s : 0.0;
  w.add_particle(Vec3(0, 0, c.r_m - delta0 - normal_offset), Vec3(tangential_speed, 0, 0),
                 Vec3::Zero(), c.r_m, lead().density_kg_m3, 0);
  w.skin_m = 0.1 * kDiameter_m;
  w.finalise();
  LinkOscillator no_link;
  Stepper stepper(w, no_link, kind, dt_s);
  stepper.initialise();
  ExcursionTracker track(tangential ? tangential_speed * dt_s : normal_offset);
  try {
    for (long k = 0; k < kSteps; ++k) {
      stepper.step();
      const double x = tangential ? w.wall_history[0][0].tangential_displacement_m.norm()
                                  : std::abs(w.position_m[0].z() - (c.r_m - delta0));
      if (!track.add(k, x)) break;
    }
  } catch (const Error&) {
    track.blew_up();
  }
  return track.result();
}

TEST(StabilityBound, NormalModeIsTheTrueBound) {
  for (double e : {1.0, 0.5, 0.04}) {
    RestingContact c;
    c.alpha = alpha_for_restitution(e, NormalTension::clip);
    for (IntegratorKind kind : kIntegrators) {
      EXPECT_TRUE(growth(c, kind, 0.95 * c.bound_s(), false).bounded()) << "e = " << e;
      EXPECT_TRUE(growth(c, kind, 1.05 * c.bound_s(), false).grown()) << "e = " << e;
    }
  }
}

TEST(StabilityBound, TangentialModeWithAndWithoutSpinIsTheTrueBound) {
  for (bool rotation : {true, false}) {
    for (double e : {1.0, 0.5, 0.04}) {
      RestingContact c;
      c.alpha = alpha_for_restitution(e, NormalTension::clip);
      c.friction = 1e3;  // sticks throughout
      c.rotation = rotation;
      if (!rotation && e < 0.5)
        continue;  // normal and tangential limits within 10 %: not separable
      ASSERT_LT(c.tangential_bound_s(), 0.9 * c.normal_bound_s())
          << "the tangential mode must bind";
      for (IntegratorKind kind : kIntegrators) {
        EXPECT_TRUE(growth(c, kind, 0.95 * c.bound_s(), true).bounded())
            << "e = " << e << " rotation " << rotation;
        EXPECT_TRUE(growth(c, kind, 1.05 * c.bound_s(), true).grown())
            << "e = " << e << " rotation " << rotation;
      }
    }
  }
}

// The link alone (no granules, undriven): z'' = -(n k / m0) z - (n c / m0) z', n = 2 for
// the two-isolator form, a position-coupled mode like the normal contact.
Excursion link_growth(LinkModel model, double zeta, IntegratorKind kind, double step_fraction) {
  World w;
  w.finalise();
  LinkOscillator link;
  link.enabled = true;
  link.model = model;
  link.mass_kg = 2.0;
  link.stiffness_N_per_m = 1e7;
  const double n = model == LinkModel::two_isolator ? 2.0 : 1.0;
  link.damping_Ns_per_m = 2 * zeta * std::sqrt(link.stiffness_N_per_m * link.mass_kg);
  link.amplitude_m = 0;  // undriven
  link.omega_rad_s = 1;
  const double omega = std::sqrt(n * link.stiffness_N_per_m / link.mass_kg);
  const double dt = step_fraction * normal_mode_step_limit_s(omega, zeta * std::sqrt(n));
  const double z0 = 1e-6;
  link.z_m = z0;
  Stepper stepper(w, link, kind, dt);
  stepper.initialise();
  ExcursionTracker track(z0);
  for (long k = 0; k < kSteps; ++k) {
    stepper.step();
    if (!track.add(k, std::abs(link.z_m))) break;
  }
  return track.result();
}

TEST(StabilityBound, LinkOscillatorIsTheTrueBound) {
  for (LinkModel model : {LinkModel::base_excited, LinkModel::two_isolator}) {
    for (double zeta : {0.0, 0.2, 1.0, 4.7}) {
      for (IntegratorKind kind : kIntegrators) {
        EXPECT_TRUE(link_growth(model, zeta, kind, 0.95).bounded()) << "zeta " << zeta;
        EXPECT_TRUE(link_growth(model, zeta, kind, 1.05).grown()) << "zeta " << zeta;
      }
    }
  }
}

// The closed forms against the figures for the old formula 2 (sqrt(1 + z^2) - z):
// 0.83x at zeta = 0.2, 0.57x at 1 (normal), 0.50x at 4.7 (tangential), to the two digits given.
TEST(StabilityBound, ClosedFormsAgainstTheHalfStepFormula) {
  auto half_step = [](double zeta) { return 2 * (std::sqrt(1 + zeta * zeta) - zeta); };
  EXPECT_NEAR(normal_mode_step_limit_s(1, 0.2) / half_step(0.2), 0.83, 0.005);
  EXPECT_NEAR(normal_mode_step_limit_s(1, 1.0) / half_step(1.0), 0.57, 0.005);
  EXPECT_NEAR(tangential_mode_step_limit_s(1, 4.7) / half_step(4.7), 0.50, 0.005);
  EXPECT_DOUBLE_EQ(normal_mode_step_limit_s(1, 0), 2.0);  // undamped leapfrog
  EXPECT_DOUBLE_EQ(tangential_mode_step_limit_s(1, 0), std::sqrt(2.0));
}

// One lead sphere resting on a steel plane (gravity along -y, as particle scenes have it),
// given a small tangential speed, with the expected impact speed chosen so that the
// bound is computed at the resting overlap: the automatic step is set by stability.
ParticleScene sticking_on_plane(double friction) {
  ParticleScene s;
  s.materials["lead"] = lead(0.04, friction);
  s.materials["steel"] = steel(0.04, friction);
  s.effects = {true, friction > 0, true, false};
  s.contact.normal_tension = NormalTension::clip;
  RestingContact c;
  const double delta0 = std::pow(c.mass_kg * kGravity_m_s2 / c.k_n(), 2.0 / 3.0);
  // Impact speed whose Hertz peak overlap is delta0 (Johnson 11.4).
  s.numerics.expected_max_speed_m_s = std::sqrt(16.0 * c.pair().E_star_Pa * std::sqrt(c.r_m) *
                                                std::pow(delta0, 2.5) / (15.0 * c.mass_kg));
  s.particles = {ParticleSpec{"lead", kDiameter_m, Vec3(0, c.r_m - delta0, 0), Vec3(1e-6, 0, 0),
                              Vec3::Zero()}};
  s.walls = {PlaneWallSpec{Vec3::Zero(), Vec3::UnitY(), "steel"}};
  return s;
}

TEST(StabilityBound, StickingContactAtTheAutomaticStepStaysBoundedForAMillionSteps) {
  ParticleScene s = sticking_on_plane(0.3);
  const TimeStepBounds b = time_step_bounds(s);
  ASSERT_EQ(b.auto_time_step_s, 0.5 * b.stability_bound_s) << "the test needs stability to bind";
  s.numerics.duration_s = 1e6 * b.auto_time_step_s;
  const ParticleResult r = run_particles(s);
  ASSERT_EQ(r.stats.steps, 1000000);
  // No energy gained: the sphere sticks and rolls (at most its initial speed) and stays
  // on the plane at its static overlap (to 1 % of it).
  EXPECT_LE(r.particles[0].velocity_m_s.norm(), 1e-6);
  RestingContact c;
  EXPECT_NEAR(r.particles[0].position_m.y(), c.r_m - c.static_overlap_m(),
              0.01 * c.static_overlap_m());
  EXPECT_LT(r.energy.relative_balance_error, 1e-3);
}

TEST(StabilityBound, OmitsTheTangentialModeWhenFrictionIsOff) {
  ParticleScene with = sticking_on_plane(0.3);
  ParticleScene without = sticking_on_plane(0.0);
  const TimeStepBounds b_with = time_step_bounds(with), b_without = time_step_bounds(without);
  RestingContact c;
  c.alpha = alpha_for_restitution(0.04, NormalTension::clip);
  c.friction = 0.3;
  c.rotation = true;
  // At this speed the wall contact's peak overlap is the static one, and the wall contact
  // (R* = r, m* = m) binds over the pair (to the stated 1e-9 of the closed form's inputs).
  EXPECT_NEAR(b_with.stability_bound_s / c.tangential_bound_s(), 1.0, 1e-6);
  EXPECT_NEAR(b_without.stability_bound_s / c.normal_bound_s(), 1.0, 1e-6);
  EXPECT_GT(b_without.stability_bound_s, 2 * b_with.stability_bound_s);
}

// Hard case (issue section 5): the same sticking contact at 0.9x the bound, 2e5 steps.
TEST(HardCases, StickingContactNearTheBound) {
  ParticleScene s = sticking_on_plane(0.3);
  const TimeStepBounds b = time_step_bounds(s);
  s.numerics.time_step_s = 0.9 * b.stability_bound_s;
  s.numerics.duration_s = 2e5 * *s.numerics.time_step_s;
  const ParticleResult r = run_particles(s);
  EXPECT_LE(r.particles[0].velocity_m_s.norm(), 1e-6);
  EXPECT_LT(r.energy.relative_balance_error, 1e-3);
}

}  // namespace
}  // namespace granudamp
