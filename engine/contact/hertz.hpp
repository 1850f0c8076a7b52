#pragma once
// Hertz elastic normal force (always on; docs/contact-laws.md "Contact laws", its
// `hertz.hpp` row; docs/model.md eqs. (8), (10), (11)): F_e = k_n delta^(3/2), k_n = (4/3) E*
// sqrt(R*), stored energy (2/5) k_n delta^(5/2). The force loop, the energy bookkeeping, the
// time-step bound and the impact closed form all take k_n from here.
#include <cmath>

namespace granudamp {

struct Hertz {
  struct param_type {
    double E_star_Pa = 0;  // 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2
  };
  static double stiffness(double E_star_Pa, double sqrt_R_star) {
    return (4.0 / 3.0) * E_star_Pa * sqrt_R_star;
  }
  static double force_N(double k_n, double overlap_m, double sqrt_overlap) {
    return k_n * overlap_m * sqrt_overlap;
  }
  static double energy_J(double k_n, double overlap_m) {
    return 0.4 * k_n * overlap_m * overlap_m * std::sqrt(overlap_m);
  }
};

// Hertz impact of two bodies (closed form, Johnson sec. 11.4): contact duration, peak
// overlap and force.
struct HertzImpact {
  double duration_s, peak_overlap_m, peak_force_N;
};
HertzImpact hertz_impact(double E_star_Pa, double R_star_m, double m_star_kg, double speed_m_s);

// Effective radius of a sphere of radius r inside a cylinder of radius R
// (docs/contact-laws.md "The bore"): relative curvatures 1/r along the axis and
// 1/r - 1/R around it; Hertz's non-conformal contact gives R* = sqrt(R' R'') / F2^3 with
// Johnson's (Greenwood's) approximation of the ellipticity factor of the approach,
// F2 = 1 - ((R''/R')^0.0684 - 1)^1.531.
double hertz_radius_inside_cylinder_m(double r_m, double cylinder_radius_m);

}  // namespace granudamp
