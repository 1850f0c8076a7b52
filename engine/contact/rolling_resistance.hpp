#pragma once
// Constant-torque rolling resistance (scene word: `effects.rolling_resistance`, with
// `rolling_friction` its mu_r; not in the paper, off by default; docs/contact-laws.md
// "Rolling resistance"): |M_r| = mu_r R* F_n opposing the relative rolling velocity w,
// regularised near w = 0: the torque is at most kRollingStopFraction I |w| / dt, I the
// inertia of the spin alone (1/I = 1/I_a + 1/I_b), so it brings the spin to rest over a
// few steps instead of reversing it every step. With the predicted velocity the capped
// update has eigenvalues of l^2 - (1 - 1.5 b) l - b/2 = 0; b = 2/3 gives the fastest
// decay (|l| = 0.58 per step), b = 1 would oscillate for ever (l = -1: the chatter).
// Needs rotation: a scene with rotation off gets NoRollingResistance. The batched pair
// kernel leaves it out (a scene with it takes the scalar loop), so it takes no select.
#include <algorithm>
#include <cmath>

#include "lanes.hpp"

namespace granudamp {

constexpr double kRollingStopFraction = 2.0 / 3.0;

struct RollingResistance {
  struct param_type {
    double rolling_friction = 0;  // mu_r
  };
  static constexpr bool enabled = true;
  static bool chosen(const LawChoice& c) { return c.rolling_resistance && c.rotation; }

  struct Result {
    Lane3 torque_on_a_Nm;  // b gets minus this
    double dissipated_J;
  };
  // w_rel = omega_a - omega_b; inv_inertia_sum = 1/I_a + 1/I_b (1/I_a for a wall).
  static Result torque(const param_type& p, const Lane3& n, const Lane3& w_rel, double R_star_m,
                       double f_n, double inv_inertia_sum, double dt_s) {
    const Lane3 w = w_rel - dot(w_rel, n) * n;
    const double w_len = std::sqrt(squared_norm(w));
    if (!(w_len > 0)) return {{0, 0, 0}, 0.0};
    const double torque = std::min(p.rolling_friction * R_star_m * std::abs(f_n),
                                   kRollingStopFraction * w_len / (inv_inertia_sum * dt_s));
    return {(-torque / w_len) * w, torque * w_len * dt_s};
  }
};

struct NoRollingResistance {
  static constexpr bool enabled = false;
  static bool chosen(const LawChoice&) { return true; }
};

}  // namespace granudamp
