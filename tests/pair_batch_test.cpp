// The batched pair kernel (engine/pair_batch.hpp) against the scalar loop's
// (evaluate_contact<Model>, engine/contact/contact.hpp) on random contacts of two equal
// lead granules: the same force, torques, tangential displacement and energy terms.
// Tolerance: 1e-12 of each quantity's scale. Both run the same law text (evaluate_lanes);
// they may differ only by rounding where the compiler fuses a multiply and add in the
// vectorised loop and not in the scalar one (1e-16 per operation, a few tens of
// operations per contact), and where the scalar loop forms the torque with Eigen's cross.
#include "engine/pair_batch.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "engine/stepper.hpp"
#include "engine/world.hpp"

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
  expect_batch_matches_scalar<
      ContactModel<Hertz, Damping<false>, Friction, NoRollingResistance, true>>(
      "damping (tension allowed), friction, rotation");
  expect_batch_matches_scalar<
      ContactModel<Hertz, Damping<true>, Friction, NoRollingResistance, true>>(
      "damping (clipped), friction, rotation");
  expect_batch_matches_scalar<
      ContactModel<Hertz, Damping<true>, Friction, NoRollingResistance, false>>(
      "damping (clipped), friction, no rotation");
  expect_batch_matches_scalar<ContactModel<Hertz, NoDamping, Friction, NoRollingResistance, true>>(
      "no damping, friction, rotation");
  expect_batch_matches_scalar<
      ContactModel<Hertz, Damping<true>, NoFriction, NoRollingResistance, false>>(
      "damping (clipped), no friction");
  expect_batch_matches_scalar<
      ContactModel<LinearSpring, Damping<true>, Friction, NoRollingResistance, true>>(
      "linear spring, damping (clipped), friction, rotation");
}

// The whole batched force loop (engine/world.cpp: the scan, the batch applied, the walls
// screened in chunks by a vectorised gap test) against the scalar loop on a bed with walls:
// 3 mm lead granules jittered on a lattice closer than their diameter in a 20 mm bore with
// two end caps (one moving with the link), friction, rotation and damping on, some granules
// placed on the bore within a few 1e-12 m of touching either way, where the screen's margin
// (1e-9 of the free radius squared, about 4e-12 m) decides whether the exact test runs.
// Fifty steps of the velocity Verlet stepper each, the link displaced and moving: every
// granule's force and torque, each wall's force and the energy tallies agree to 1e-12 of
// their scale (the two paths differ by rounding only, where the compiler fuses a multiply
// and add in one and not the other), and the same wall contacts are active. The scalar path
// is the one a bed of two materials takes; here it is taken by giving the World no batch.
TEST(PairBatch, TheBatchedForceLoopMatchesTheScalarLoopOnABedWithWalls) {
  const double r = kRadius_m, bore = 10e-3, length = 40e-3, packed = 25e-3;
  auto make = [&](bool batched) {
    World w;
    w.effects = {true, true, true, false};
    w.contact.normal_tension = NormalTension::clip;
    w.pair = {make_pair_constants(14e9, 0.39, 14e9, 0.39, 1.118, 0.3, 0)};
    // One granule-wall constant per wall ([wall * material_count + material]).
    const PairConstants on_wall = make_pair_constants(14e9, 0.39, 2.06e11, 0.3, 1.118, 0.3, 0);
    w.wall_pair = {on_wall, on_wall, on_wall};
    Wall tube;
    tube.shape = WallShape::cylinder_inside;
    tube.normal = Vec3::UnitZ();
    tube.radius_m = bore;
    tube.moves_with_link = true;
    tube.name = "bore";
    Wall floor;
    floor.point_m = Vec3(0, 0, 0);
    floor.normal = Vec3::UnitZ();
    floor.moves_with_link = true;
    floor.name = "floor";
    Wall ceiling;
    ceiling.point_m = Vec3(0, 0, length);
    ceiling.normal = -Vec3::UnitZ();
    ceiling.name = "ceiling";
    w.walls = {tube, floor, ceiling};
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> jitter(-0.02 * r, 0.02 * r), unit(-1, 1);
    const double a = 1.97 * r;  // spacing: neighbours overlap by about 0.03 r
    for (double z = r * 0.99; z < packed; z += a) {
      for (double x = -bore + r; x < bore - r; x += a) {
        for (double y = -bore + r; y < bore - r; y += a) {
          if (std::hypot(x, y) > bore - 1.02 * r) continue;
          w.add_particle(Vec3(x + jitter(rng), y + jitter(rng), z + jitter(rng)),
                         Vec3(unit(rng), unit(rng), unit(rng)) * 0.01,
                         Vec3(unit(rng), unit(rng), unit(rng)) * 10.0, r, 11400, 0);
        }
      }
    }
    // On the bore, apart from the lattice and from each other: just touching, just clear,
    // and within the screen's margin either way.
    const double z0 = packed + 4 * r;
    double angle = 0;
    for (const double gap : {-1e-9, -3e-12, -1e-13, 1e-13, 3e-12, 1e-9, 1e-7}) {
      const double rho = bore - r - gap;
      w.add_particle(Vec3(rho * std::cos(angle), rho * std::sin(angle), z0), Vec3::Zero(),
                     Vec3::Zero(), r, 11400, 0);
      angle += 0.8;  // 0.8 rad of the bore apart: 6.8 mm, more than a diameter
    }
    w.skin_m = 0.1 * 2 * r;
    w.threads = 1;
    w.finalise();
    if (!batched) w.pair_batch_.clear();
    return w;
  };
  World wb = make(true), ws = make(false);
  ASSERT_GT(wb.size(), 150);
  LinkOscillator link_b, link_s;
  for (LinkOscillator* l : {&link_b, &link_s}) {
    l->enabled = true;
    l->model = LinkModel::prescribed;
    l->excited = true;
    l->amplitude_m = 5e-6;
    l->omega_rad_s = 2 * 3.141592653589793 * 230;
  }
  Stepper sb(wb, link_b, IntegratorKind::velocity_verlet, 1e-7);
  Stepper ss(ws, link_s, IntegratorKind::velocity_verlet, 1e-7);
  sb.initialise();
  ss.initialise();
  int wall_contacts = 0;
  for (int step = 0; step < 50; ++step) {
    sb.step();
    ss.step();
    double f_scale = 0, t_scale = 0;
    for (int i = 0; i < wb.size(); ++i) {
      f_scale = std::max(f_scale, ws.force_N[i].norm());
      t_scale = std::max(t_scale, ws.torque_Nm[i].norm());
    }
    for (int i = 0; i < wb.size(); ++i) {
      ASSERT_LE((wb.force_N[i] - ws.force_N[i]).norm(), 1e-12 * f_scale)
          << "step " << step << " granule " << i;
      ASSERT_LE((wb.torque_Nm[i] - ws.torque_Nm[i]).norm(), 1e-12 * t_scale)
          << "step " << step << " granule " << i;
    }
    const StepTally &tb = sb.tally(), &ts = ss.tally();
    for (std::size_t k = 0; k < wb.walls.size(); ++k) {
      EXPECT_LE((tb.wall_force_N[k] - ts.wall_force_N[k]).norm(), 1e-12 * f_scale * wb.size());
    }
    EXPECT_NEAR(tb.dissipated_normal_J, ts.dissipated_normal_J,
                1e-12 * std::abs(ts.dissipated_normal_J) + 1e-30);
    EXPECT_NEAR(tb.friction_work_J, ts.friction_work_J,
                1e-12 * std::abs(ts.friction_work_J) + 1e-30);
    EXPECT_NEAR(tb.link_work_J, ts.link_work_J, 1e-12 * std::abs(ts.link_work_J) + 1e-30);
    EXPECT_EQ(tb.worst_particle, ts.worst_particle);
    wall_contacts = 0;
    for (std::size_t k = 0; k < wb.walls.size(); ++k) {
      for (int i = 0; i < wb.size(); ++i) {
        ASSERT_EQ(wb.wall_history[k][i].active, ws.wall_history[k][i].active)
            << "step " << step << " wall " << k << " granule " << i;
        wall_contacts += wb.wall_history[k][i].active;
      }
    }
  }
  // The bed must exercise both: wall contacts that touch and pair contacts.
  EXPECT_GT(wall_contacts, 10);
  EXPECT_GT(sb.tally().dissipated_normal_J, 0);
}

}  // namespace
}  // namespace granudamp
