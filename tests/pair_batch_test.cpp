// The batched pair kernel (engine/pair_batch.hpp) against the scalar loop's
// (evaluate_contact<Model>, engine/contact/contact.hpp) on random contacts of two equal
// lead granules: the same force, torques, tangential displacement and energy terms.
// Tolerance: 1e-12 of each quantity's scale. Both run the same law text (evaluate_lanes);
// they may differ only by rounding where the compiler fuses a multiply and add in the
// vectorised loop and not in the scalar one (1e-16 per operation, a few tens of
// operations per contact), and where the scalar loop forms the torque with Eigen's cross.
#include "engine/pair_batch.hpp"

#include <gtest/gtest.h>

#include <random>

namespace granudamp {
namespace {

constexpr double kRadius_m = 1.5e-3;
constexpr double kDt_s = 2e-7;

struct Sample {
  ContactKinematics c;
  ContactHistory h;
  Vec3 d;  // x_b - x_a
  Vec3 v_rel, spin_term;
};

template <class Model>
void expect_batch_matches_scalar(const char* name) {
  SCOPED_TRACE(name);
  PairConstants p = make_pair_constants(14e9, 0.39, 14e9, 0.39, 1.118, 0.3, 0);
  // The linear law's k: about Hertz's secant stiffness k_n sqrt(delta) at a 1e-5 m overlap
  // of 3 mm lead (k_n = 3.0e8 N/m^1.5), so both branches of the tangential law occur.
  p.normal_stiffness_N_per_m = 1e6;
  const double mass = 11400 * 4.0 / 3.0 * 3.141592653589793 * kRadius_m * kRadius_m * kRadius_m;
  const ContactScale scale = ContactScale::of(kRadius_m / 2, mass / 2);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1, 1), overlap(1e-8, 2e-5);
  std::vector<Sample> samples(PairBatch::kCapacity);
  PairBatch q;
  q.count = PairBatch::kCapacity;
  for (int k = 0; k < q.count; ++k) {
    Sample& s = samples[k];
    const Vec3 n = Vec3(unit(rng), unit(rng), unit(rng)).normalized();
    const double delta = overlap(rng);
    s.d = (2 * kRadius_m - delta) * n;
    s.v_rel = 0.5 * Vec3(unit(rng), unit(rng), unit(rng));
    const Vec3 om_a = 300 * Vec3(unit(rng), unit(rng), unit(rng));
    const Vec3 om_b = 300 * Vec3(unit(rng), unit(rng), unit(rng));
    s.spin_term = kRadius_m * om_a + kRadius_m * om_b;
    // A third start afresh, the others with a stored displacement (small: sticking;
    // large: slipping) and last step's overlap, or a gap.
    if (k % 3 != 0) {
      s.h.tangential_displacement_m =
          (k % 3 == 1 ? 1e-9 : 1e-5) * Vec3(unit(rng), unit(rng), unit(rng));
      s.h.overlap_m = k % 5 == 0 ? -1e-6 : overlap(rng);
      s.h.active = true;
    }
    const double dist = s.d.norm();
    s.c.normal = s.d / dist;
    s.c.overlap_m = 2 * kRadius_m - dist;
    s.c.arm_a_m = s.c.arm_b_m = kRadius_m;
    s.c.relative_velocity_m_s = s.v_rel;
    if constexpr (Model::rotation) s.c.relative_velocity_m_s += s.spin_term.cross(s.c.normal);
    s.c.scale = &scale;
    q.dx[k] = s.d.x();
    q.dy[k] = s.d.y();
    q.dz[k] = s.d.z();
    q.dist2[k] = s.d.squaredNorm();
    q.vx[k] = s.v_rel.x();
    q.vy[k] = s.v_rel.y();
    q.vz[k] = s.v_rel.z();
    q.wx[k] = s.spin_term.x();
    q.wy[k] = s.spin_term.y();
    q.wz[k] = s.spin_term.z();
    q.xix[k] = s.h.tangential_displacement_m.x();
    q.xiy[k] = s.h.tangential_displacement_m.y();
    q.xiz[k] = s.h.tangential_displacement_m.z();
    q.prev_overlap[k] = s.h.overlap_m;
  }
  evaluate_batch<Model>(q, p, scale, kRadius_m, kDt_s);
  int slipping = 0;
  auto near = [](const Vec3& a, const Vec3& b) {
    return (a - b).norm() <= 1e-12 * b.norm() + 1e-300;
  };
  for (int k = 0; k < q.count; ++k) {
    Sample& s = samples[k];
    const ContactForce cf = evaluate_contact<Model>(p, s.c, s.h, kDt_s);
    EXPECT_TRUE(near(Vec3(q.fx[k], q.fy[k], q.fz[k]), cf.force_on_a_N)) << k;
    EXPECT_NEAR(q.overlap[k], s.c.overlap_m, 1e-12 * s.c.overlap_m) << k;
    EXPECT_NEAR(q.normal_J[k], cf.dissipated_normal_J,
                1e-12 * std::abs(cf.dissipated_normal_J) + 1e-300)
        << k;
    if constexpr (Model::friction::enabled) {
      EXPECT_TRUE(near(Vec3(q.xix[k], q.xiy[k], q.xiz[k]), s.h.tangential_displacement_m)) << k;
      const double scale_J = std::abs(cf.friction_work_J) + std::abs(cf.friction_spring_change_J);
      EXPECT_NEAR(q.work_J[k], cf.friction_work_J, 1e-12 * scale_J + 1e-300) << k;
      EXPECT_NEAR(q.spring_change_J[k], cf.friction_spring_change_J, 1e-12 * scale_J + 1e-300) << k;
      const Vec3 f_t = cf.force_on_a_N + cf.normal_force_N * s.c.normal;
      if (f_t.norm() >= 0.999999 * p.friction * std::abs(cf.normal_force_N)) ++slipping;
    }
    if constexpr (Model::rotation) {
      EXPECT_TRUE(near(Vec3(q.tx[k], q.ty[k], q.tz[k]), cf.torque_on_a_Nm)) << k;
      EXPECT_TRUE(near(Vec3(q.tx[k], q.ty[k], q.tz[k]), cf.torque_on_b_Nm)) << k;
    }
  }
  if constexpr (Model::friction::enabled) {
    // The sample must cover both branches of the tangential law for the check to mean
    // anything.
    EXPECT_GT(slipping, 10);
    EXPECT_LT(slipping, q.count - 10);
  }
}

TEST(PairBatch, EveryBatchedModelMatchesTheScalarLaws) {
  expect_batch_matches_scalar<ContactModel<Hertz, Damping<false>, Friction, NoRollingResistance, true>>(
      "damping (tension allowed), friction, rotation");
  expect_batch_matches_scalar<ContactModel<Hertz, Damping<true>, Friction, NoRollingResistance, true>>(
      "damping (clipped), friction, rotation");
  expect_batch_matches_scalar<ContactModel<Hertz, Damping<true>, Friction, NoRollingResistance, false>>(
      "damping (clipped), friction, no rotation");
  expect_batch_matches_scalar<ContactModel<Hertz, NoDamping, Friction, NoRollingResistance, true>>(
      "no damping, friction, rotation");
  expect_batch_matches_scalar<ContactModel<Hertz, Damping<true>, NoFriction, NoRollingResistance, false>>(
      "damping (clipped), no friction");
  expect_batch_matches_scalar<
      ContactModel<LinearSpring, Damping<true>, Friction, NoRollingResistance, true>>(
      "linear spring, damping (clipped), friction, rotation");
}

}  // namespace
}  // namespace granudamp
