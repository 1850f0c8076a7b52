#pragma once
// Linear normal spring (scene word: `linear`, chosen by `contact.normal_law: "linear"` with
// `contact.normal_stiffness_N_per_m`; docs/contact-laws.md
// "Writing a law: the linear spring, a worked example"): F_e = k delta with a
// constant k, stored energy (1/2) k delta^2 — the Hooke spring of LAMMPS's `hooke` and of
// Cundall and Strack. With Tsuji damping (damping.hpp: c_n = alpha sqrt(m* F_e/delta)) the
// dashpot is constant, c_n = alpha sqrt(m* k): the linear spring-dashpot, whose impact has a
// closed form (damping ratio alpha/2, restitution exp(-pi zeta / sqrt(1 - zeta^2)), contact
// duration pi / (omega sqrt(1 - zeta^2))). Not in the paper; the worked example of adding a
// law, and the usual reference model of DEM codes.
#include <cmath>
#include <numbers>
#include <string_view>

#include "hertz.hpp"

namespace granudamp {

struct LinearSpring {
  static constexpr std::string_view scene_word = "linear";
  static bool chosen(const LawChoice& c) { return c.normal_law == scene_word; }
  struct param_type {
    double normal_stiffness_N_per_m = 0;  // k
  };
  static constexpr double exponent = 1.0;
  struct Stiffness {
    double k, sqrt_k;
  };
  [[gnu::always_inline]] static Stiffness stiffness(const param_type& p, const ContactScale&) {
    return {p.normal_stiffness_N_per_m, std::sqrt(p.normal_stiffness_N_per_m)};
  }
  [[gnu::always_inline]] static double force_N(const Stiffness& k, double overlap_m, double) {
    return k.k * overlap_m;
  }
  [[gnu::always_inline]] static double root_secant_shape(double) { return 1.0; }
  static double energy_J(const Stiffness& k, double overlap_m) {
    return 0.5 * k.k * overlap_m * overlap_m;
  }
  static double tangent_stiffness(const Stiffness& k, double) { return k.k; }
  // Undamped: a half period of omega = sqrt(k/m*); the peak overlap v/omega.
  static Impact impact(const param_type& p, double, double m_star_kg, double speed_m_s) {
    const double omega = std::sqrt(p.normal_stiffness_N_per_m / m_star_kg);
    return {std::numbers::pi / omega, speed_m_s / omega,
            p.normal_stiffness_N_per_m * speed_m_s / omega};
  }
};

}  // namespace granudamp
