#pragma once
// A contact model: one law of each family (docs/contact-laws.md), composed the way
// HOOMD-blue composes its pair evaluators. Each law (hertz.hpp or linear.hpp for the
// normal force, damping.hpp, friction.hpp, rolling_resistance.hpp) holds its parameters,
// its force over the lane type of lanes.hpp, its stored energy, its part of the stability
// bound and static flags; evaluate_lanes<Model> inlines the enabled ones, so a law a scene
// switches off is not in the loop. The scalar loop (evaluate_contact), the batched pair
// kernel (pair_batch.hpp) and the energy bookkeeping (contact_energy_J) all come here:
// each law is written once. laws.hpp lists the laws a scene can pick.
#include <Eigen/Geometry>

#include "damping.hpp"
#include "friction.hpp"
#include "hertz.hpp"
#include "linear.hpp"
#include "rolling_resistance.hpp"

namespace granudamp {

// Constants of one material pair (granule-granule or granule-wall), fixed for a run: the
// parameters of every law, so one record serves whichever laws a scene enables.
struct PairConstants : Hertz::param_type,
                       LinearSpring::param_type,
                       DampingParams,
                       Friction::param_type,
                       RollingResistance::param_type {};

// Pair constants from two materials (docs/contact-laws.md "Combined constants"). The
// linear spring's stiffness is the scene's (contact.normal_stiffness_N_per_m), not a
// material's: set it on the result.
PairConstants make_pair_constants(double E1_Pa, double nu1, double E2_Pa, double nu2, double alpha,
                                  double friction, double rolling_friction);

// The laws a scene enables. kRotation: spins are integrated, so the contact point's
// velocity has spin terms and contacts exert torques; without it neither is computed.
template <class NormalLaw, class DampingLaw, class FrictionLaw, class RollingLaw, bool kRotation>
struct ContactModel {
  static_assert(!RollingLaw::enabled || kRotation, "rolling resistance acts on spins");
  using normal = NormalLaw;
  using damping = DampingLaw;
  using friction = FrictionLaw;
  using rolling = RollingLaw;
  static constexpr bool rotation = kRotation && (FrictionLaw::enabled || RollingLaw::enabled);
  // A contact history is stored and written only for the tangential spring.
  static constexpr bool needs_history = FrictionLaw::enabled;
};

// The constants of the enabled laws for one contact scale: hoisted out of the batched
// loop, computed per contact in the scalar loop of a polydisperse bed.
template <class Model>
struct LawConstants {
  typename Model::normal::Stiffness normal;
  double damping = 0;        // c_n / Model::normal::root_secant_shape(delta)
  Friction::Stiffness friction{};
  [[gnu::always_inline]] static LawConstants of(const PairConstants& p, const ContactScale& s) {
    LawConstants k;
    k.normal = Model::normal::stiffness(p, s);
    if constexpr (Model::damping::enabled) {
      k.damping = Model::damping::template coefficient<typename Model::normal>(p, s, k.normal);
    }
    if constexpr (Model::friction::enabled) k.friction = Friction::stiffness(p, p.alpha, s);
    return k;
  }
};

// One contact as the laws see it, on one lane.
struct LaneContact {
  Lane3 normal;               // unit, from a towards b (or towards the wall)
  double overlap_m;           // > 0
  Lane3 relative_velocity_m_s;  // of a's contact point relative to b's
  Lane3 tangential_displacement_m;  // the stored spring (friction only)
  double prev_overlap_m;            // last step's (not positive: new contact)
};

// What the laws hand back for one lane.
struct LaneForce {
  Lane3 force_on_a_N;       // b gets minus this
  Lane3 tangential_force_N;  // its tangential part (friction only), for the torques
  double normal_force_N;     // magnitude of the applied normal force (>= 0 when clipped)
  double dissipated_normal_J;
  double friction_work_J;           // Friction::Result::work_J (friction only)
  double friction_spring_change_J;  // Friction::Result::spring_change_J (friction only)
  Lane3 tangential_displacement_m;  // the spring advanced (friction only)
};

// The normal, damping and tangential laws on one lane (docs/model.md eqs. (8)-(16)).
template <class Model>
[[gnu::always_inline]] inline LaneForce evaluate_lanes(const PairConstants& p,
                                                       const LawConstants<Model>& k,
                                                       const LaneContact& c, double dt_s) {
  using Normal = typename Model::normal;
  LaneForce out;
  const Lane3& n = c.normal;
  const double delta = c.overlap_m;
  const double sqrt_delta = std::sqrt(delta);
  const double elastic = Normal::force_N(k.normal, delta, sqrt_delta);
  const double v_n = dot(c.relative_velocity_m_s, n);  // > 0 approaching
  double f_n = elastic;
  out.dissipated_normal_J = 0;
  if constexpr (Model::damping::enabled) {
    const double c_n = k.damping * Normal::root_secant_shape(sqrt_delta);
    f_n = Model::damping::total_N(elastic, c_n, v_n);
    // The damper's share: applied minus elastic force, times the approach distance.
    out.dissipated_normal_J = (f_n - elastic) * v_n * dt_s;
  }
  out.normal_force_N = f_n;
  out.force_on_a_N = -f_n * n;
  out.friction_work_J = 0;
  out.friction_spring_change_J = 0;
  out.tangential_force_N = {0, 0, 0};
  out.tangential_displacement_m = c.tangential_displacement_m;
  if constexpr (Model::friction::enabled) {
    const Lane3 v_t = c.relative_velocity_m_s - v_n * n;
    const Friction::Result t = Friction::force<Model::damping::enabled>(
        p, k.friction, n, v_t, delta, sqrt_delta, std::sqrt(sqrt_delta), f_n, c.prev_overlap_m,
        out.tangential_displacement_m, dt_s);
    out.friction_work_J = t.work_J;
    out.friction_spring_change_J = t.spring_change_J;
    // Component by component: GCC does not scalarise a copy of one aggregate member into
    // another, and a loop holding such a copy is not vectorised.
    const double ftx = t.force_on_a_N.x, fty = t.force_on_a_N.y, ftz = t.force_on_a_N.z;
    out.tangential_force_N = {ftx, fty, ftz};
    out.force_on_a_N = {out.force_on_a_N.x + ftx, out.force_on_a_N.y + fty,
                        out.force_on_a_N.z + ftz};
  }
  return out;
}

// What one contact evaluation hands back to the scalar loop.
struct ContactForce {
  Vec3 force_on_a_N;      // force on body a (b gets minus this)
  Vec3 torque_on_a_Nm;    // about a's centre (rotation only)
  Vec3 torque_on_b_Nm;    // about b's centre (rotation only)
  double normal_force_N;  // magnitude of the applied normal force (>= 0 when clipped)
  double dissipated_normal_J;
  double friction_work_J;           // Friction::Result::work_J (friction only)
  double friction_spring_change_J;  // Friction::Result::spring_change_J (friction only)
  double dissipated_rolling_J;
};

// Geometry of one contact as seen from body a.
struct ContactKinematics {
  Vec3 normal;                           // unit, from a towards b (or towards the wall)
  double overlap_m;                      // > 0
  Vec3 relative_velocity_m_s;            // of a's contact point relative to b's
  Vec3 relative_angular_velocity_rad_s;  // omega_a - omega_b (rolling only)
  double arm_a_m, arm_b_m;               // centre-to-contact distances (arm_b = 0 for a wall)
  double inv_inertia_sum = 0;            // 1/I_a + 1/I_b (1/I_a for a wall): rolling only
  const ContactScale* scale;
};

// One contact evaluated on its own (the scalar loop): the lane laws, the torques from the
// arms, rolling resistance. Updates the history (friction only).
template <class Model>
[[gnu::always_inline]] inline ContactForce evaluate_contact(const PairConstants& p,
                                                            const ContactKinematics& c,
                                                            ContactHistory& h, double dt_s) {
  const LawConstants<Model> k = LawConstants<Model>::of(p, *c.scale);
  LaneContact lc;
  lc.normal = lane(c.normal);
  lc.overlap_m = c.overlap_m;
  lc.relative_velocity_m_s = lane(c.relative_velocity_m_s);
  if constexpr (Model::friction::enabled) {
    lc.tangential_displacement_m = lane(h.tangential_displacement_m);
    lc.prev_overlap_m = h.overlap_m;
  } else {
    lc.tangential_displacement_m = {0, 0, 0};
    lc.prev_overlap_m = 0;
  }
  const LaneForce lf = evaluate_lanes<Model>(p, k, lc, dt_s);
  ContactForce out;
  out.force_on_a_N = vec(lf.force_on_a_N);
  out.normal_force_N = lf.normal_force_N;
  out.dissipated_normal_J = lf.dissipated_normal_J;
  out.friction_work_J = lf.friction_work_J;
  out.friction_spring_change_J = lf.friction_spring_change_J;
  out.dissipated_rolling_J = 0;
  if constexpr (Model::rotation) {
    const Vec3 n_cross_t = c.normal.cross(vec(lf.tangential_force_N));
    out.torque_on_a_Nm = c.arm_a_m * n_cross_t;
    out.torque_on_b_Nm = c.arm_b_m * n_cross_t;
  }
  if constexpr (Model::friction::enabled) h.tangential_displacement_m = vec(lf.tangential_displacement_m);
  if constexpr (Model::rolling::enabled) {
    const RollingResistance::Result r = RollingResistance::torque(
        p, lc.normal, lane(c.relative_angular_velocity_rad_s), c.scale->R_star_m,
        lf.normal_force_N, c.inv_inertia_sum, dt_s);
    out.torque_on_a_Nm += vec(r.torque_on_a_Nm);
    out.torque_on_b_Nm -= vec(r.torque_on_a_Nm);
    out.dissipated_rolling_J = r.dissipated_J;
  }
  return out;
}

// Energy a contact stores (the normal law's, plus the tangential spring when it has a
// history): the same stiffness code as the force.
template <class Normal>
double contact_energy_J(const PairConstants& p, const ContactScale& s, double overlap_m,
                        const ContactHistory* h) {
  double e = Normal::energy_J(Normal::stiffness(p, s), overlap_m);
  if (h) {
    e += Friction::energy_J(Friction::stiffness(p.G_star_Pa, s.sqrt_R_star, std::sqrt(overlap_m)),
                            h->tangential_displacement_m);
  }
  return e;
}

}  // namespace granudamp
