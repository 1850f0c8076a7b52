#pragma once
// Hertz elastic normal force (scene word: `hertz`, the normal law unless `contact.normal_law`
// names another; docs/contact-laws.md "Contact laws", its `hertz.hpp` row; docs/model.md
// eqs. (8), (10), (11)):
// F_e = k_n delta^(3/2), k_n = (4/3) E* sqrt(R*), stored energy (2/5) k_n delta^(5/2). A
// normal law declares what the rest of the engine needs of it (linear.hpp is the other):
// its parameters, its force and stored energy, the root of its secant stiffness F_e/delta
// (Tsuji's damping scales with it), its exponent (the restitution map and the damping
// ratio of its linearised mode), its tangent stiffness (the stability bound) and its
// impact closed form (the time step's contact duration).
#include <cmath>
#include <string_view>

#include "lanes.hpp"

namespace granudamp {

// A two-body impact without damping (closed form): contact duration, peak overlap and force.
struct Impact {
  double duration_s, peak_overlap_m, peak_force_N;
};
using HertzImpact = Impact;

struct Hertz {
  static constexpr std::string_view scene_word = "hertz";
  static bool chosen(const LawChoice& c) { return c.normal_law == scene_word; }
  struct param_type {
    double E_star_Pa = 0;               // 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2
    double sqrt_hertz_coefficient = 0;  // sqrt((4/3) E*): sqrt(k_n) with no root per contact
  };
  static void prepare(param_type& p) { p.sqrt_hertz_coefficient = std::sqrt(4.0 / 3.0 * p.E_star_Pa); }
  // F_e = k delta^exponent.
  static constexpr double exponent = 1.5;
  // The constants of one contact scale, hoisted out of the batched loop: k_n and its root.
  struct Stiffness {
    double k, sqrt_k;
  };
  static double stiffness(double E_star_Pa, double sqrt_R_star) {
    return (4.0 / 3.0) * E_star_Pa * sqrt_R_star;
  }
  [[gnu::always_inline]] static Stiffness stiffness(const param_type& p, const ContactScale& s) {
    return {stiffness(p.E_star_Pa, s.sqrt_R_star), p.sqrt_hertz_coefficient * s.quarter_R_star};
  }
  [[gnu::always_inline]] static double force_N(const Stiffness& k, double overlap_m,
                                               double sqrt_overlap) {
    return k.k * overlap_m * sqrt_overlap;
  }
  // sqrt(F_e / delta) / sqrt(k): delta^(1/4).
  [[gnu::always_inline]] static double root_secant_shape(double sqrt_overlap) {
    return std::sqrt(sqrt_overlap);
  }
  static double energy_J(const Stiffness& k, double overlap_m) {
    return 0.4 * k.k * overlap_m * overlap_m * std::sqrt(overlap_m);
  }
  // dF_e/ddelta, the linearised mode's stiffness.
  static double tangent_stiffness(const Stiffness& k, double overlap_m) {
    return 1.5 * k.k * std::sqrt(overlap_m);
  }
  static Impact impact(const param_type& p, double R_star_m, double m_star_kg, double speed_m_s);
};

// Hertz impact of two bodies (closed form, Johnson sec. 11.4).
Impact hertz_impact(double E_star_Pa, double R_star_m, double m_star_kg, double speed_m_s);

// Effective radius of a sphere of radius r inside a cylinder of radius R
// (docs/contact-laws.md "The bore"): relative curvatures 1/r along the axis and
// 1/r - 1/R around it; Hertz's non-conformal contact gives R* = sqrt(R' R'') / F2^3 with
// Johnson's (Greenwood's) approximation of the ellipticity factor of the approach,
// F2 = 1 - ((R''/R')^0.0684 - 1)^1.531.
double hertz_radius_inside_cylinder_m(double r_m, double cylinder_radius_m);

}  // namespace granudamp
