#pragma once
// Tsuji damping (scene words: `restitution` or `damping_alpha`, and
// `contact.normal_tension`; docs/contact-laws.md "Contact laws", the rows of
// `damping.hpp`; docs/model.md eq. (9)): c_n = alpha sqrt(m* k_n) delta^(1/4), finite
// (zero) as delta -> 0. With
// `normal_tension: clip` the total normal force may not turn attractive. A scene whose
// every alpha is 0 gets NoDamping: no damping term is computed at all.
#include <algorithm>

namespace granudamp {

// One record for both clip variants, so a pair's constants serve either.
struct DampingParams {
  double alpha = 0;                    // Tsuji damping constant
  double sqrt_normal_coefficient = 0;  // sqrt((4/3) E*), so c_n needs no root of constants
};

template <bool kClip>
struct Damping {
  using param_type = DampingParams;
  static constexpr bool enabled = true;
  static constexpr bool clip = kClip;
  // sqrt(m* k_n) delta^(1/4) from precomputed roots: sqrt(m*), R*^(1/4), delta^(1/4).
  static double coefficient(const param_type& p, double sqrt_m_star, double quarter_R_star,
                            double quarter_overlap) {
    return p.alpha * sqrt_m_star * p.sqrt_normal_coefficient * quarter_R_star * quarter_overlap;
  }
  // Total normal force (repulsive positive) from the elastic part and approach speed.
  static double total_N(double elastic_N, double c_n, double approach_speed_m_s) {
    const double f = elastic_N + c_n * approach_speed_m_s;
    if constexpr (kClip) return std::max(f, 0.0);
    return f;
  }
};

// alpha = 0 everywhere: the elastic force alone (clipping cannot act on it).
struct NoDamping {
  static constexpr bool enabled = false;
  static constexpr bool clip = false;
};

}  // namespace granudamp
