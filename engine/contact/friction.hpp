#pragma once
// Mindlin no-slip tangential spring with Coulomb slip (scene word: `effects.friction`,
// with `friction` and `friction_wall` its mu; docs/contact-laws.md "Contact laws", the
// rows of `friction.hpp`; docs/model.md eqs. (12)-(16)): k_t = 8 G* sqrt(R* delta),
// c_t = alpha sqrt(m* k_t),
// |F_t| <= mu |F_n|. The stored displacement is rotated into the current tangent plane
// (keeping its length) and, when k_t changes with the overlap, rescaled by
// sqrt(k_t,old / k_t,new) so the stored energy (1/2) k_t |xi|^2 is unchanged: the plain
// Mindlin spring would create or destroy (1/2)|xi|^2 dk_t every step, energy no physical
// mechanism accounts for. With friction off a scene gets NoFriction: no tangential
// force, and no contact history is stored or written.
#include <Eigen/Core>
#include <cmath>

namespace granudamp {

using Vec3 = Eigen::Vector3d;

// Per-contact state kept for the contact's life (friction on, or contact events).
struct ContactHistory {
  Vec3 tangential_displacement_m = Vec3::Zero();
  double overlap_m = -1;  // last step's overlap (negative: gap), for event timing
  int event = -1;         // index into the event log, or -1
  bool active = false;
};

struct Friction {
  struct param_type {
    double G_star_Pa = 0;                 // 1/G* = 2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2
    double friction = 0;                  // Coulomb mu
    double tangential_damping_ratio = 0;  // c_t / c_n = sqrt(8 G* / ((4/3) E*))
  };
  static constexpr bool enabled = true;

  static double stiffness(double G_star_Pa, double sqrt_R_star, double sqrt_overlap) {
    return 8.0 * G_star_Pa * sqrt_R_star * sqrt_overlap;
  }
  static double energy_J(double k_t, const Vec3& xi) { return 0.5 * k_t * xi.squaredNorm(); }
  // What the spring of a contact that touched last step holds (its overlap then): the
  // energy it releases when the contact opens and its history is cleared.
  static double stored_J(const param_type& p, double sqrt_R_star, const ContactHistory& h) {
    return energy_J(stiffness(p.G_star_Pa, sqrt_R_star, std::sqrt(h.overlap_m)),
                    h.tangential_displacement_m);
  }

  // The energy the slider and dashpot take is work_J - spring_change_J. The two are kept
  // apart because they are summed differently over a run: work_J is a power times dt,
  // integrated by the trapezoidal rule between force instants, while spring_change_J is
  // an exact difference of stored energies that telescopes to the final minus the
  // initial spring energy only if each step's change is counted once, in full
  // (docs/contact-laws.md "Energy bookkeeping").
  struct Result {
    Vec3 force_on_a_N;
    double work_J;           // work the relative tangential motion did against the force
    double spring_change_J;  // stored energy after this step minus before
  };
  // The tangential force on a for relative tangential velocity v_t, normal n, overlap
  // delta (its root given), applied normal force f_n and normal damping coefficient c_n
  // (kDamped false: no damping term); advances the history's displacement.
  template <bool kDamped>
  [[gnu::always_inline]] static Result force(const param_type& p, const Vec3& n, const Vec3& v_t,
                                             double sqrt_R_star, double overlap_m,
                                             double sqrt_overlap, double c_n, double f_n,
                                             ContactHistory& h, double dt_s) {
    Vec3& xi = h.tangential_displacement_m;
    const double k_t = stiffness(p.G_star_Pa, sqrt_R_star, sqrt_overlap);
    const double xi_len2 = xi.squaredNorm();
    if (xi_len2 > 0) {
      // Rotate into the tangent plane keeping the length, and rescale by
      // (k_t,old / k_t,new)^(1/2) = (delta_old / delta)^(1/4) to keep the stored energy.
      const double prev_overlap = h.overlap_m > 0 ? h.overlap_m : overlap_m;
      xi -= xi.dot(n) * n;
      const double len2 = xi.squaredNorm();
      if (len2 > 0) xi *= std::sqrt(xi_len2 / len2 * std::sqrt(prev_overlap / overlap_m));
    }
    const double stored_before = energy_J(k_t, xi);
    xi += v_t * dt_s;
    Vec3 f_t = -k_t * xi;
    if constexpr (kDamped) f_t -= (c_n * p.tangential_damping_ratio) * v_t;  // alpha sqrt(m* k_t)
    const double limit = p.friction * std::abs(f_n);
    const double f_t_len2 = f_t.squaredNorm();
    if (f_t_len2 > limit * limit) {
      // Gross slip, eqs. (14)-(16): force at the Coulomb limit along the trial force;
      // the spring keeps just the displacement that carries it.
      f_t *= limit / std::sqrt(f_t_len2);
      xi = -f_t / k_t;
    }
    return {f_t, -f_t.dot(v_t) * dt_s, energy_J(k_t, xi) - stored_before};
  }
};

struct NoFriction {
  static constexpr bool enabled = false;
};

}  // namespace granudamp
