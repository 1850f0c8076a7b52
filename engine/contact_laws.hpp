#pragma once
// The contact laws, one small type each (docs/model.md "Contacts"; docs/contact-laws.md).
// A ContactModel composes one law of each family; the force loops are templates over the
// model, so a law a scene disables is not in the loop at all (the HOOMD-blue evaluator pattern).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace granudamp {

using Vec3 = Eigen::Vector3d;

// Constants of one material pair (granule-granule or granule-wall), fixed for a run.
struct PairConstants {
  double E_star_Pa = 0;    // 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2
  double G_star_Pa = 0;    // 1/G* = 2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2
  double alpha = 0;        // Tsuji damping constant, docs/model.md eq. (9)
  double friction = 0;     // Coulomb mu
  double rolling_friction = 0;
  // Derived, so the contact loop needs no square roots of constants:
  double sqrt_normal_coefficient = 0;   // sqrt((4/3) E*)
  double tangential_damping_ratio = 0;  // c_t / c_n = sqrt(8 G* / ((4/3) E*))
};

// Per-contact state kept for the contact's life.
struct ContactHistory {
  Vec3 tangential_displacement_m = Vec3::Zero();
  double overlap_m = -1;  // last step's overlap (negative: gap), for event timing
  int event = -1;         // index into the event log, or -1
  bool active = false;
};

// What one contact evaluation hands back to the loop.
struct ContactForce {
  Vec3 force_on_a_N;       // force on body a (b gets minus this)
  Vec3 torque_on_a_Nm;     // about a's centre
  Vec3 torque_on_b_Nm;     // about b's centre
  double normal_force_N;   // magnitude of the applied normal force (>= 0 when clipped)
  double dissipated_normal_J;
  double dissipated_friction_J;
  double dissipated_rolling_J;
};

// Hertz elastic normal force, docs/model.md eq. (8),(10): F = k_n delta^(3/2),
// k_n = (4/3) E* sqrt(R*). Potential energy (2/5) k_n delta^(5/2).
struct HertzNormal {
  static double stiffness(const PairConstants& p, double R_star_m) {
    return (4.0 / 3.0) * p.E_star_Pa * std::sqrt(R_star_m);
  }
  static double energy_J(double k_n, double overlap_m) {
    return 0.4 * k_n * overlap_m * overlap_m * std::sqrt(overlap_m);
  }
};

// Tsuji damping, docs/model.md eq. (9): c_n = alpha sqrt(m* k_n) delta^(1/4); finite (zero)
// as delta -> 0. kClip: the total normal force may not turn attractive.
template <bool kClip>
struct TsujiDamping {
  static constexpr bool clip = kClip;
  // Total normal force (repulsive positive) from the elastic part and approach speed.
  static double total(double elastic_N, double c_n, double approach_speed_m_s) {
    const double f = elastic_N + c_n * approach_speed_m_s;
    if constexpr (kClip) return std::max(f, 0.0);
    return f;
  }
};

// Mindlin no-slip stiffness k_t = 8 G* sqrt(R* delta) with Coulomb slip, docs/model.md
// eqs. (12)-(16). The stored displacement is rotated into the current tangent plane
// (keeping its length) and, when k_t changes with the overlap, rescaled by
// sqrt(k_t,old / k_t,new) so the stored energy (1/2) k_t |xi|^2 is unchanged: the plain
// Mindlin spring would create or destroy (1/2)|xi|^2 dk_t every step, energy no physical
// mechanism accounts for. Tangential damping c_t = alpha sqrt(m* k_t), as for the normal.
struct MindlinTangential {
  static constexpr bool enabled = true;
};
struct NoTangential {
  static constexpr bool enabled = false;
};

// Constant-torque rolling resistance (not in the paper, off by default):
// |M_r| = mu_r R* F_n opposing the relative rolling velocity w, regularised near w = 0
// (docs/contact-laws.md "Rolling resistance"): the torque is at most
// kRollingStopFraction I |w| / dt, I the inertia of the spin alone (1/I = 1/I_a + 1/I_b),
// so it brings the spin to rest over a few steps instead of reversing it every step.
// With the predicted velocity the capped update has eigenvalues of
// l^2 - (1 - 1.5 b) l - b/2 = 0; b = 2/3 gives the fastest decay (|l| = 0.58 per step),
// b = 1 would oscillate for ever (l = -1: the chatter).
constexpr double kRollingStopFraction = 2.0 / 3.0;
struct ConstantTorqueRolling {
  static constexpr bool enabled = true;
};
struct NoRolling {
  static constexpr bool enabled = false;
};

template <class Damping, class Tangential, class Rolling>
struct ContactModel {
  using damping = Damping;
  using tangential = Tangential;
  using rolling = Rolling;
  static constexpr bool needs_rotation = Tangential::enabled || Rolling::enabled;
};

// Geometry of one contact as seen from body a.
struct ContactKinematics {
  Vec3 normal;            // unit, from a towards b (or towards the wall)
  double overlap_m;       // > 0
  Vec3 relative_velocity_m_s;  // of a's contact point relative to b's
  Vec3 relative_angular_velocity_rad_s;  // omega_a - omega_b (rolling)
  double arm_a_m, arm_b_m;     // centre-to-contact distances (arm_b = 0 for a wall)
  double inv_inertia_sum = 0;  // 1/I_a + 1/I_b (1/I_a for a wall): rolling only
  double R_star_m, m_star_kg;
  double sqrt_R_star, quarter_R_star, sqrt_m_star;  // R*^(1/2), R*^(1/4), m*^(1/2)
};

// Effective radius and mass of a contact with their roots (computed once per radius pair
// where the bed is monodisperse).
struct ContactScale {
  double R_star_m = 0, m_star_kg = 0, sqrt_R_star = 0, quarter_R_star = 0, sqrt_m_star = 0;
  static ContactScale of(double R_star_m, double m_star_kg) {
    ContactScale s;
    s.R_star_m = R_star_m;
    s.m_star_kg = m_star_kg;
    s.sqrt_R_star = std::sqrt(R_star_m);
    s.quarter_R_star = std::sqrt(s.sqrt_R_star);
    s.sqrt_m_star = std::sqrt(m_star_kg);
    return s;
  }
  void apply(ContactKinematics& c) const {
    c.R_star_m = R_star_m;
    c.m_star_kg = m_star_kg;
    c.sqrt_R_star = sqrt_R_star;
    c.quarter_R_star = quarter_R_star;
    c.sqrt_m_star = sqrt_m_star;
  }
};

// One contact evaluation: forces, torques, and the energy each dissipative part took
// this step (docs/model.md eqs. (8)-(18)). Updates the history.
template <class Model>
[[gnu::always_inline]] inline ContactForce evaluate_contact(const PairConstants& p, const ContactKinematics& c,
                                     ContactHistory& h, double dt_s) {
  ContactForce out;
  const Vec3& n = c.normal;
  const double delta = c.overlap_m;
  const double sqrt_delta = std::sqrt(delta);
  const double quarter_delta = std::sqrt(sqrt_delta);
  const double k_n = (4.0 / 3.0) * p.E_star_Pa * c.sqrt_R_star;  // HertzNormal::stiffness
  const double elastic = k_n * delta * sqrt_delta;
  // sqrt(m* k_n) delta^(1/4) from the precomputed roots.
  const double c_n =
      p.alpha * c.sqrt_m_star * p.sqrt_normal_coefficient * c.quarter_R_star * quarter_delta;
  const double v_n = c.relative_velocity_m_s.dot(n);  // > 0 approaching
  const double f_n = Model::damping::total(elastic, c_n, v_n);
  out.normal_force_N = f_n;
  // The damper's share: applied minus elastic force, times the approach distance.
  out.dissipated_normal_J = (f_n - elastic) * v_n * dt_s;
  out.force_on_a_N = -f_n * n;
  out.torque_on_a_Nm.setZero();
  out.torque_on_b_Nm.setZero();
  out.dissipated_friction_J = 0;
  out.dissipated_rolling_J = 0;

  if constexpr (Model::tangential::enabled) {
    const Vec3 v_t = c.relative_velocity_m_s - v_n * n;
    Vec3& xi = h.tangential_displacement_m;
    const double k_t = 8.0 * p.G_star_Pa * c.sqrt_R_star * sqrt_delta;
    const double xi_len2 = xi.squaredNorm();
    if (xi_len2 > 0) {
      // Rotate into the tangent plane keeping the length, and rescale by
      // (k_t,old / k_t,new)^(1/2) = (delta_old / delta)^(1/4) to keep the stored energy.
      const double prev_overlap = h.overlap_m > 0 ? h.overlap_m : delta;
      xi -= xi.dot(n) * n;
      const double len2 = xi.squaredNorm();
      if (len2 > 0) xi *= std::sqrt(xi_len2 / len2 * std::sqrt(prev_overlap / delta));
    }
    const double stored_before = 0.5 * k_t * xi.squaredNorm();
    xi += v_t * dt_s;
    const double c_t = c_n * p.tangential_damping_ratio;  // alpha sqrt(m* k_t)
    Vec3 f_t = -k_t * xi - c_t * v_t;
    const double limit = p.friction * std::abs(f_n);
    const double f_t_len2 = f_t.squaredNorm();
    if (f_t_len2 > limit * limit) {
      // Gross slip, eqs. (14)-(16): force at the Coulomb limit along the trial force;
      // the spring keeps just the displacement that carries it.
      f_t *= limit / std::sqrt(f_t_len2);
      xi = -f_t / k_t;
    }
    // What the slider and dashpot took: the work the relative tangential motion did
    // against the force, less what the spring now stores beyond before.
    out.dissipated_friction_J =
        -f_t.dot(v_t) * dt_s - (0.5 * k_t * xi.squaredNorm() - stored_before);
    out.force_on_a_N += f_t;
    out.torque_on_a_Nm = c.arm_a_m * n.cross(f_t);
    out.torque_on_b_Nm = c.arm_b_m * n.cross(f_t);
  }

  if constexpr (Model::rolling::enabled) {
    const Vec3 w = c.relative_angular_velocity_rad_s - c.relative_angular_velocity_rad_s.dot(n) * n;
    const double w_len = w.norm();
    if (w_len > 0) {
      const double torque = std::min(p.rolling_friction * c.R_star_m * std::abs(f_n),
                                     kRollingStopFraction * w_len / (c.inv_inertia_sum * dt_s));
      const Vec3 m_r = -torque * w / w_len;
      out.torque_on_a_Nm += m_r;
      out.torque_on_b_Nm -= m_r;
      out.dissipated_rolling_J = torque * w_len * dt_s;
    }
  }
  return out;
}

}  // namespace granudamp
