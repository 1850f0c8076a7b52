// The automatic time step and the stability bound (docs/numerics.md).
//
// Accuracy first: a contact must be resolved by enough steps for the restitution and
// the Hertz peak to come out right, so "auto" takes the Hertz contact duration at the
// largest expected impact speed divided by kStepsPerContact. Stability second: each
// linearised mode at the peak overlap of that impact (normal; tangential, with the
// rolling inertia of a sphere, when friction is on; the link oscillator) has the step
// limit of engine/stability.hpp, derived from the amplification matrix of the update as
// implemented (damping with the predicted velocity). "auto" also stays below
// kStabilitySafety times that bound and below kRayleighFraction of the Rayleigh time.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "contact/laws.hpp"
#include "error.hpp"
#include "run_setup.hpp"
#include "simulate.hpp"
#include "stability.hpp"
#include "world.hpp"

namespace granudamp {
namespace {

constexpr double kStepsPerContact = 50.0;
// Half the bound: the bound is exact only for the linearised mode at the expected peak
// overlap; a harder impact, several contacts on one granule and the Hertz stiffening
// within a step all raise the effective frequency, and at half the bound a mode with
// twice the frequency (four times the stiffness) is still stable.
constexpr double kStabilitySafety = 0.5;
constexpr double kRayleighFraction = 0.3;

double rayleigh_time_s(const Material& m, double radius_m) {
  const double shear = m.youngs_modulus_Pa / (2 * (1 + m.poisson_ratio));
  return std::numbers::pi * radius_m * std::sqrt(m.density_kg_m3 / shear) /
         (0.1631 * m.poisson_ratio + 0.8766);
}

// One kind of contact the bed will have: its surface pair's own constants (each law's
// parameters, its alpha), its effective radius and mass.
struct ContactCase {
  PairConstants p;
  double R_star, m_star;
};

// The step limits of one kind of contact, from the laws' own stiffness and damping: the
// normal law's tangent stiffness at the peak overlap of the expected impact and its
// damping ratio with Tsuji's dashpot; the tangential spring's with the rolling inertia.
template <class Normal>
void bound_contact(const ContactCase& c, double speed, const Effects& effects, TimeStepBounds& b) {
  const bool rotation = effects.rotation;
  const Impact impact = Normal::impact(c.p, c.R_star, c.m_star, speed);
  const ContactScale scale = ContactScale::of(c.R_star, c.m_star);
  const double k_lin = Normal::tangent_stiffness(Normal::stiffness(c.p, scale), impact.peak_overlap_m);
  const double k_t =
      Friction::stiffness(c.p.G_star_Pa, scale.sqrt_R_star, std::sqrt(impact.peak_overlap_m));
  // A sphere's contact point moves 7/2 times as far tangentially per unit impulse as its
  // centre when it can roll (1 + m r^2 / I = 7/2).
  const double inertia_factor = rotation ? 3.5 : 1.0;
  const double omega_n = std::sqrt(k_lin / c.m_star);
  const double omega_t = std::sqrt(k_t * inertia_factor / c.m_star);
  const double zeta_n = Damping<true>::normal_damping_ratio<Normal>(c.p.alpha);
  const double zeta_t = Friction::damping_ratio(c.p.alpha, inertia_factor);
  // Without friction there is no tangential spring (NoFriction): no tangential mode.
  const double bound = effects.friction ? std::min(normal_mode_step_limit_s(omega_n, zeta_n),
                                                   tangential_mode_step_limit_s(omega_t, zeta_t))
                                        : normal_mode_step_limit_s(omega_n, zeta_n);
  b.contact_time_s = b.contact_time_s > 0 ? std::min(b.contact_time_s, impact.duration_s)
                                          : impact.duration_s;
  b.stability_bound_s =
      b.stability_bound_s > 0 ? std::min(b.stability_bound_s, bound) : bound;
}

void finish(TimeStepBounds& b) {
  b.auto_time_step_s = std::min({b.contact_time_s / kStepsPerContact,
                                 kStabilitySafety * b.stability_bound_s,
                                 kRayleighFraction * b.rayleigh_time_s});
}

// How many granules a damper scene will hold, without building its packing: the count,
// the mass over a granule's mass, or the fill ratio times the bore's volume at a solid
// fraction of 0.64 (random close packing, above what the lattice places): an upper
// estimate, which keeps the bound on the safe side.
double expected_granule_count(const DamperScene& s) {
  const double r = 0.5 * s.granules.diameter_m;
  const double granule_volume = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  if (s.granules.count) return *s.granules.count;
  if (s.granules.mass_kg) return *s.granules.mass_kg / (s.granules.material.density_kg_m3 * granule_volume);
  const double R = 0.5 * s.link.inner_diameter_m;
  const double bore = std::numbers::pi * R * R * s.link.length_m;
  return s.granules.fill_ratio.value_or(1.0) * 0.64 * bore / granule_volume;
}

template <class Normal>
TimeStepBounds damper_bounds(const DamperScene& s) {
  TimeStepBounds b;
  const Material& g = s.granules.material;
  const double r = 0.5 * s.granules.diameter_m;
  b.rayleigh_time_s = rayleigh_time_s(g, r);
  if (s.numerics.expected_max_speed_m_s) {
    b.expected_max_speed_m_s = *s.numerics.expected_max_speed_m_s;
  } else {
    // A granule falling across the bore, plus twice the link's velocity amplitude as the
    // bare link would have it at this frequency (granules meet a wall moving the other
    // way).
    const double fall = s.effects.gravity ? std::sqrt(2 * 9.81 * s.link.inner_diameter_m) : 0.0;
    const double T = std::pow(10.0, bare_transmissibility_dB(s.link, s.excitation.frequency_Hz) / 20);
    const double link_speed =
        s.excitation.displacement_amplitude_m() * s.excitation.angular_frequency_rad_s() * T;
    b.expected_max_speed_m_s = std::max(fall + 2 * link_speed, 0.05);
  }
  const double mass = g.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  // Each surface with the constants the run gives it: the granules' alpha between
  // granules, the wall's (wall.restitution) against the walls.
  const auto [gg, gw] = damper_pair_constants(s);
  bound_contact<Normal>({gg, r / 2, mass / 2}, b.expected_max_speed_m_s, s.effects, b);
  bound_contact<Normal>({gw, r, mass}, b.expected_max_speed_m_s, s.effects, b);
  Wall bore;
  bore.shape = WallShape::cylinder_inside;
  bore.radius_m = 0.5 * s.link.inner_diameter_m;
  bound_contact<Normal>({gw, wall_contact_radius_m(bore, r), mass}, b.expected_max_speed_m_s,
                        s.effects, b);
  const bool no_granules = expected_granule_count(s) == 0;
  if (no_granules && s.link.model != LinkModel::prescribed) {
    // No granule, no contact mode: the link's own mode is the only one (the DEM path of
    // a bare link). The contact time still sets the accuracy limit of "auto".
    b.stability_bound_s = std::numeric_limits<double>::max();
  }
  if (s.link.model != LinkModel::prescribed) {
    // The link oscillator is integrated by the same explicit scheme, and it is the other
    // body of every granule-wall contact: its stiffness is the isolators' plus, at worst,
    // every granule pressing on it at the peak overlap of the expected impact (a light
    // link on a heavy bed is limited by this, not by the granules), with the wall's
    // dashpot.
    const Impact impact = Normal::impact(gw, r, mass, b.expected_max_speed_m_s);
    const ContactScale scale = ContactScale::of(r, mass);
    const typename Normal::Stiffness k_n = Normal::stiffness(gw, scale);
    const double k_contact = Normal::tangent_stiffness(k_n, impact.peak_overlap_m);
    const double c_contact = Damping<true>::coefficient<Normal>(gw, scale, k_n) *
                             Normal::root_secant_shape(std::sqrt(impact.peak_overlap_m));
    const double granules = expected_granule_count(s);
    const double n = s.link.model == LinkModel::two_isolator ? 2.0 : 1.0;
    const double k = n * s.link.stiffness_N_per_m + granules * k_contact;
    const double c = n * s.link.damping_Ns_per_m + granules * c_contact;
    const double omega = std::sqrt(k / s.link.mass_kg);
    const double zeta = c / (2 * std::sqrt(k * s.link.mass_kg));
    b.stability_bound_s = std::min(b.stability_bound_s, normal_mode_step_limit_s(omega, zeta));
  }
  finish(b);
  return b;
}

template <class Normal>
TimeStepBounds particle_bounds(const ParticleScene& s) {
  TimeStepBounds b;
  double speed = 0, extent = 0;
  for (const ParticleSpec& p : s.particles) {
    speed = std::max(speed, p.velocity_m_s.norm() + p.angular_velocity_rad_s.norm() * p.diameter_m / 2);
    extent = std::max(extent, p.position_m.norm());
  }
  // Two particles meeting head-on, plus what gravity can add across the scene.
  b.expected_max_speed_m_s = s.numerics.expected_max_speed_m_s
                                 ? *s.numerics.expected_max_speed_m_s
                                 : std::max(2 * speed + (s.effects.gravity ? std::sqrt(2 * 9.81 * 2 * extent) : 0.0), 1e-3);
  for (const ParticleSpec& p : s.particles) {
    const Material& m = s.materials.at(p.material);
    const double r = p.diameter_m / 2;
    const double t_r = rayleigh_time_s(m, r);
    b.rayleigh_time_s = b.rayleigh_time_s > 0 ? std::min(b.rayleigh_time_s, t_r) : t_r;
    const double mass = m.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    // Each pair with its own constants, as the run builds them (run_particles.cpp).
    const PairConstants pp = particle_pair_constants(s, p.material, p.material);
    bound_contact<Normal>({pp, r / 2, mass / 2}, b.expected_max_speed_m_s, s.effects, b);
    for (const PlaneWallSpec& w : s.walls) {
      const PairConstants pw = particle_pair_constants(s, p.material, w.material);
      bound_contact<Normal>({pw, r, mass}, b.expected_max_speed_m_s, s.effects, b);
    }
  }
  if (s.particles.empty()) b.contact_time_s = b.stability_bound_s = b.rayleigh_time_s = 1e-3;
  finish(b);
  return b;
}

}  // namespace

TimeStepBounds time_step_bounds(const DamperScene& s) {
  return with_chosen(NormalLaws{}, law_choice(s.contact, s.effects, true),
                     [&]<class Normal>() { return damper_bounds<Normal>(s); });
}

TimeStepBounds time_step_bounds(const ParticleScene& s) {
  return with_chosen(NormalLaws{}, law_choice(s.contact, s.effects, true),
                     [&]<class Normal>() { return particle_bounds<Normal>(s); });
}

// Picks the step a scene runs with, or refuses one above the stability bound.
double choose_time_step(const Numerics& n, const TimeStepBounds& b, RunStats& stats) {
  stats.stability_bound_s = b.stability_bound_s;
  if (!n.time_step_s) {
    stats.time_step_auto = true;
    return b.auto_time_step_s;
  }
  const double dt = *n.time_step_s;
  if (dt > b.stability_bound_s) {
    const Error unstable(ErrorKind::refused, "/numerics/time_step_s",
                         "time step " + number_text(dt) + " s is above the stability bound " +
                             number_text(b.stability_bound_s) + " s for impacts up to " +
                             number_text(b.expected_max_speed_m_s) + " m/s",
                         "at most the bound, or \"auto\" = " + number_text(b.auto_time_step_s) +
                             " s; numerics.allow_unstable_time_step runs it anyway");
    if (!n.allow_unstable_time_step) throw unstable;
    stats.warnings.push_back(unstable.message());
  }
  return dt;
}

}  // namespace granudamp
