#pragma once
// Tsuji damping (scene words: `restitution` or `damping_alpha`, and
// `contact.normal_tension`; docs/contact-laws.md "Contact laws", the rows of
// `damping.hpp`; docs/model.md eq. (9)): c_n = alpha sqrt(m* F_e/delta), with F_e/delta the
// normal law's secant stiffness — for Hertz alpha sqrt(m* k_n) delta^(1/4), finite (zero) as
// delta -> 0; for the linear spring a constant dashpot. With `normal_tension: clip` the
// total normal force may not turn attractive. A scene whose every alpha is 0 gets
// NoDamping: no damping term is computed at all.
#include <algorithm>
#include <cmath>

#include "lanes.hpp"

namespace granudamp {

// One record for both clip variants, so a pair's constants serve either.
struct DampingParams {
  double alpha = 0;  // Tsuji damping constant
};

template <bool kClip>
struct Damping {
  using param_type = DampingParams;
  static constexpr bool enabled = true;
  static constexpr bool clip = kClip;
  static bool chosen(const LawChoice& c) { return c.damped && c.clip == kClip; }
  // c_n / Normal::root_secant_shape(delta): alpha sqrt(m*) sqrt(k), the constant part.
  template <class Normal>
  [[gnu::always_inline]] static double coefficient(const param_type& p, const ContactScale& s,
                                                   const typename Normal::Stiffness& k) {
    return p.alpha * s.sqrt_m_star * k.sqrt_k;
  }
  // Total normal force (repulsive positive) from the elastic part and approach speed.
  [[gnu::always_inline]] static double total_N(double elastic_N, double c_n,
                                               double approach_speed_m_s) {
    const double f = elastic_N + c_n * approach_speed_m_s;
    if constexpr (kClip) return std::max(f, 0.0);
    return f;
  }
  // Damping ratio of the linearised normal mode, c_n / (2 sqrt(m* dF_e/ddelta)): the secant
  // over the tangent stiffness of a power law delta^p is 1/p, so zeta = alpha / (2 sqrt p).
  template <class Normal>
  static double normal_damping_ratio(double alpha) {
    return alpha / (2 * std::sqrt(Normal::exponent));
  }
};

// alpha = 0 everywhere: the elastic force alone (clipping cannot act on it).
struct NoDamping {
  static constexpr bool enabled = false;
  static constexpr bool clip = false;
  static bool chosen(const LawChoice&) { return true; }
};

}  // namespace granudamp
