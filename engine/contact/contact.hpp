#pragma once
// A contact model: one law of each family (docs/contact-laws.md), composed the way
// HOOMD-blue composes its pair evaluators. Each law (hertz.hpp, damping.hpp,
// friction.hpp, rolling_resistance.hpp) holds its parameters, force, stored energy and
// static flags; evaluate_contact<Model> inlines the enabled ones, so a law a scene
// switches off is not in the loop, and the energy bookkeeping (contact_energy_J) calls
// the same stiffness code. Pair and wall contacts both come here.
#include <Eigen/Geometry>

#include "damping.hpp"
#include "friction.hpp"
#include "hertz.hpp"
#include "rolling_resistance.hpp"

namespace granudamp {

// Constants of one material pair (granule-granule or granule-wall), fixed for a run: the
// parameters of every law, so one record serves whichever laws a scene enables.
struct PairConstants : Hertz::param_type,
                       DampingParams,
                       Friction::param_type,
                       RollingResistance::param_type {};

// Pair constants from two materials (docs/contact-laws.md "Combined constants").
PairConstants make_pair_constants(double E1_Pa, double nu1, double E2_Pa, double nu2, double alpha,
                                  double friction, double rolling_friction);

// The laws a scene enables. kRotation: spins are integrated, so the contact point's
// velocity has spin terms and contacts exert torques; without it neither is computed.
template <class DampingLaw, class FrictionLaw, class RollingLaw, bool kRotation>
struct ContactModel {
  static_assert(!RollingLaw::enabled || kRotation, "rolling resistance acts on spins");
  using damping = DampingLaw;
  using friction = FrictionLaw;
  using rolling = RollingLaw;
  static constexpr bool rotation = kRotation && (FrictionLaw::enabled || RollingLaw::enabled);
  // A contact history is stored and written only for the tangential spring.
  static constexpr bool needs_history = FrictionLaw::enabled;
};

// What one contact evaluation hands back to the loop.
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

// Effective radius and mass of a contact with their roots (computed once per radius pair
// where the bed is monodisperse).
// No default values: the force loop makes one per contact only in polydisperse beds.
struct ContactScale {
  double R_star_m, m_star_kg, sqrt_R_star, quarter_R_star, sqrt_m_star;
  static ContactScale of(double R_star_m, double m_star_kg) {
    ContactScale s;
    s.R_star_m = R_star_m;
    s.m_star_kg = m_star_kg;
    s.sqrt_R_star = std::sqrt(R_star_m);
    s.quarter_R_star = std::sqrt(s.sqrt_R_star);
    s.sqrt_m_star = std::sqrt(m_star_kg);
    return s;
  }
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

// One contact evaluation: forces, torques, and the energy each dissipative part took
// this step (docs/model.md eqs. (8)-(18)). Updates the history (friction only).
template <class Model>
[[gnu::always_inline]] inline ContactForce evaluate_contact(const PairConstants& p,
                                                            const ContactKinematics& c,
                                                            ContactHistory& h, double dt_s) {
  ContactForce out;
  const ContactScale& s = *c.scale;
  const Vec3& n = c.normal;
  const double delta = c.overlap_m;
  const double sqrt_delta = std::sqrt(delta);
  const double k_n = Hertz::stiffness(p.E_star_Pa, s.sqrt_R_star);
  const double elastic = Hertz::force_N(k_n, delta, sqrt_delta);
  const double v_n = c.relative_velocity_m_s.dot(n);  // > 0 approaching
  double c_n = 0, f_n = elastic;
  out.dissipated_normal_J = 0;
  if constexpr (Model::damping::enabled) {
    c_n = Model::damping::coefficient(p, s.sqrt_m_star, s.quarter_R_star, std::sqrt(sqrt_delta));
    f_n = Model::damping::total_N(elastic, c_n, v_n);
    // The damper's share: applied minus elastic force, times the approach distance.
    out.dissipated_normal_J = (f_n - elastic) * v_n * dt_s;
  }
  out.normal_force_N = f_n;
  out.force_on_a_N = -f_n * n;
  out.friction_work_J = 0;
  out.friction_spring_change_J = 0;
  out.dissipated_rolling_J = 0;
  if constexpr (Model::rotation) {
    out.torque_on_a_Nm.setZero();
    out.torque_on_b_Nm.setZero();
  }
  if constexpr (Model::friction::enabled) {
    const Vec3 v_t = c.relative_velocity_m_s - v_n * n;
    const Friction::Result t = Friction::force<Model::damping::enabled>(
        p, n, v_t, s.sqrt_R_star, delta, sqrt_delta, c_n, f_n, h, dt_s);
    out.friction_work_J = t.work_J;
    out.friction_spring_change_J = t.spring_change_J;
    out.force_on_a_N += t.force_on_a_N;
    if constexpr (Model::rotation) {
      out.torque_on_a_Nm = c.arm_a_m * n.cross(t.force_on_a_N);
      out.torque_on_b_Nm = c.arm_b_m * n.cross(t.force_on_a_N);
    }
  }
  if constexpr (Model::rolling::enabled) {
    const RollingResistance::Result r = RollingResistance::torque(
        p, n, c.relative_angular_velocity_rad_s, s.R_star_m, f_n, c.inv_inertia_sum, dt_s);
    out.torque_on_a_Nm += r.torque_on_a_Nm;
    out.torque_on_b_Nm -= r.torque_on_a_Nm;
    out.dissipated_rolling_J = r.dissipated_J;
  }
  return out;
}

// Energy a contact stores (Hertz, plus the tangential spring when it has a history):
// the same stiffness code as the force.
inline double contact_energy_J(const PairConstants& p, double sqrt_R_star, double overlap_m,
                               const ContactHistory* h) {
  const double sqrt_delta = std::sqrt(overlap_m);
  double e = Hertz::energy_J(Hertz::stiffness(p.E_star_Pa, sqrt_R_star), overlap_m);
  if (h) {
    e += Friction::energy_J(Friction::stiffness(p.G_star_Pa, sqrt_R_star, sqrt_delta),
                            h->tangential_displacement_m);
  }
  return e;
}

}  // namespace granudamp
