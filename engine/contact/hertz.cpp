#include "hertz.hpp"

namespace granudamp {

Impact Hertz::impact(const param_type& p, double R_star_m, double m_star_kg, double speed_m_s) {
  return hertz_impact(p.E_star_Pa, R_star_m, m_star_kg, speed_m_s);
}

Impact hertz_impact(double E_star_Pa, double R_star_m, double m_star_kg, double speed_m_s) {
  // delta_max = (15 m* v^2 / (16 E* sqrt R*))^(2/5),
  // duration = 2 (delta_max / v) * integral_0^1 (1 - x^(5/2))^(-1/2) dx.
  const double delta = std::pow(
      15.0 * m_star_kg * speed_m_s * speed_m_s / (16.0 * E_star_Pa * std::sqrt(R_star_m)), 0.4);
  const double integral =
      0.4 * std::tgamma(0.4) * std::tgamma(0.5) / std::tgamma(0.9);  // B(2/5, 1/2) / (5/2)
  Impact out;
  out.peak_overlap_m = delta;
  out.peak_force_N =
      Hertz::stiffness(E_star_Pa, std::sqrt(R_star_m)) * delta * std::sqrt(delta);
  out.duration_s = 2.0 * delta / speed_m_s * integral;
  return out;
}

double hertz_radius_inside_cylinder_m(double r_m, double cylinder_radius_m) {
  const double axial = r_m;                                           // 1/R' = 1/r + 0
  const double around = 1.0 / (1.0 / r_m - 1.0 / cylinder_radius_m);  // 1/R'' = 1/r - 1/R
  const double f2 = 1.0 - std::pow(std::pow(around / axial, 0.0684) - 1.0, 1.531);
  return std::sqrt(axial * around) / (f2 * f2 * f2);
}

}  // namespace granudamp
