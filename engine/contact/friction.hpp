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

#include "lanes.hpp"

namespace granudamp {

// Per-contact state kept for the contact's life (friction on, or contact events).
struct ContactHistory {
  Vec3 tangential_displacement_m = Vec3::Zero();
  double overlap_m = -1;  // last step's overlap (negative: gap), for event timing
  int event = -1;         // index into the event log, or -1
  bool active = false;
};

struct Friction {
  struct param_type {
    double G_star_Pa = 0;                // 1/G* = 2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2
    double friction = 0;                 // Coulomb mu
    double sqrt_mindlin_coefficient = 0;  // sqrt(8 G*): sqrt(k_t) with no root per contact
  };
  static void prepare(param_type& p) { p.sqrt_mindlin_coefficient = std::sqrt(8.0 * p.G_star_Pa); }
  static constexpr bool enabled = true;
  static bool chosen(const LawChoice& c) { return c.friction; }

  static double stiffness(double G_star_Pa, double sqrt_R_star, double sqrt_overlap) {
    return 8.0 * G_star_Pa * sqrt_R_star * sqrt_overlap;
  }
  // The constants of one contact scale, hoisted out of the batched loop:
  // k_t = k_per_root * delta^(1/2), c_t = c_per_quarter * delta^(1/4).
  struct Stiffness {
    double k_per_root, c_per_quarter;
  };
  [[gnu::always_inline]] static Stiffness stiffness(const param_type& p, double alpha,
                                                    const ContactScale& s) {
    return {stiffness(p.G_star_Pa, s.sqrt_R_star, 1.0),
            alpha * s.sqrt_m_star * p.sqrt_mindlin_coefficient * s.quarter_R_star};
  }
  // Damping ratio of the linearised tangential mode, c_t / (2 sqrt(k_t m* / f)), f the
  // factor by which the contact point moves more than the centre per unit impulse.
  static double damping_ratio(double alpha, double inertia_factor) {
    return alpha * std::sqrt(inertia_factor) / 2;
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
    Lane3 force_on_a_N;
    double work_J;           // work the relative tangential motion did against the force
    double spring_change_J;  // stored energy after this step minus before
  };
  // The tangential force on a for relative tangential velocity v_t, normal n, overlap
  // delta (its square and fourth roots given), applied normal force f_n (kDamped false:
  // no damping term); advances the stored displacement xi, whose overlap last step was
  // prev_overlap_m (not positive: the contact is new). Branch-free (lanes.hpp).
  template <bool kDamped>
  [[gnu::always_inline]] static Result force(const param_type& p, const Stiffness& k,
                                             const Lane3& n, const Lane3& v_t, double overlap_m,
                                             double sqrt_overlap, double quarter_overlap,
                                             double f_n, double prev_overlap_m, Lane3& xi,
                                             double dt_s) {
    const double k_t = k.k_per_root * sqrt_overlap;
    // Rotate into the tangent plane keeping the length, and rescale by
    // (k_t,old / k_t,new)^(1/2) = (delta_old / delta)^(1/4) to keep the stored energy.
    const double xi_len2 = squared_norm(xi);
    const double prev = select(prev_overlap_m > 0, prev_overlap_m, overlap_m);
    const Lane3 in_plane = xi - dot(xi, n) * n;
    const double len2 = squared_norm(in_plane);
    const double rescaled = std::sqrt(xi_len2 / select(len2 > 0, len2, 1.0) * std::sqrt(prev / overlap_m));
    const double scale = select((xi_len2 > 0) & (len2 > 0), rescaled, 1.0);
    xi = select(xi_len2 > 0, scale * in_plane, xi);
    const double stored_before = 0.5 * k_t * squared_norm(xi);
    xi = xi + dt_s * v_t;
    Lane3 f_t = -k_t * xi;
    if constexpr (kDamped) f_t = f_t - (k.c_per_quarter * quarter_overlap) * v_t;
    const double limit = p.friction * std::abs(f_n);
    const double f_t_len2 = squared_norm(f_t);
    // Gross slip, eqs. (14)-(16): force at the Coulomb limit along the trial force; the
    // spring keeps just the displacement that carries it.
    const bool slip = f_t_len2 > limit * limit;
    f_t = select(slip, (limit / std::sqrt(select(f_t_len2 > 0, f_t_len2, 1.0))) * f_t, f_t);
    xi = select(slip, -f_t / k_t, xi);
    return {f_t, -dot(f_t, v_t) * dt_s, 0.5 * k_t * squared_norm(xi) - stored_before};
  }
};

struct NoFriction {
  static constexpr bool enabled = false;
  static bool chosen(const LawChoice&) { return true; }
};

}  // namespace granudamp
