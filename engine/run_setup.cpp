#include "run_setup.hpp"

#include "contact/laws.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace granudamp {

double restitution_alpha(double restitution, const ContactOptions& contact) {
  const double exponent = with_chosen(NormalLaws{}, law_choice(contact, {}, true),
                                      []<class Normal>() { return Normal::exponent; });
  return alpha_for_restitution(restitution, contact.normal_tension, exponent);
}

double material_alpha(const Material& m, const ContactOptions& contact) {
  return m.damping_alpha ? *m.damping_alpha : restitution_alpha(m.restitution.value_or(1.0), contact);
}

PairConstants with_scene_laws(PairConstants p, const ContactOptions& contact) {
  // The linear normal law's spring is the scene's, one for every surface.
  p.normal_stiffness_N_per_m = contact.normal_stiffness_N_per_m.value_or(0);
  return p;
}

DamperPairConstants damper_pair_constants(const DamperScene& s) {
  const Material& g = s.granules.material;
  const double alpha = material_alpha(g, s.contact);
  const double wall_alpha =
      s.wall.restitution ? restitution_alpha(*s.wall.restitution, s.contact) : alpha;
  return {with_scene_laws(make_pair_constants(g.youngs_modulus_Pa, g.poisson_ratio,
                                              g.youngs_modulus_Pa, g.poisson_ratio, alpha,
                                              g.friction, g.rolling_friction),
                          s.contact),
          with_scene_laws(make_pair_constants(g.youngs_modulus_Pa, g.poisson_ratio,
                                              s.wall.youngs_modulus_Pa, s.wall.poisson_ratio,
                                              wall_alpha, s.granules.friction_wall,
                                              g.rolling_friction),
                          s.contact)};
}

std::complex<double> fit_sinusoid(const std::vector<double>& t_s, const std::vector<double>& y,
                                  double omega) {
  // docs/model.md "What is measured": y ~ a cos(wt) + b sin(wt) + c by least squares;
  // Y = a - i b so that y = c + Re(Y e^{iwt}).
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < t_s.size(); ++k) {
    const Eigen::Vector3d basis(std::cos(omega * t_s[k]), std::sin(omega * t_s[k]), 1.0);
    A += basis * basis.transpose();
    rhs += basis * y[k];
  }
  const Eigen::Vector3d coef = A.ldlt().solve(rhs);
  return {coef[0], -coef[1]};
}

double RunClock::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

double remaining_s(double elapsed_s, double first_fraction, double fraction) {
  const double done = fraction - first_fraction;
  if (!(done > 1e-9) || !(elapsed_s >= 0)) return -1;  // not known yet
  return elapsed_s * (1 - fraction) / done;
}

void RunClock::tick(long step, std::string_view phase, double fraction, double simulated_s,
                    double overall_fraction) {
  if (step % 256 != 0) return;
  if (first_fraction_ < 0) first_fraction_ = overall_fraction;
  if (options_.cancel && options_.cancel->load(std::memory_order_relaxed)) throw Cancelled();
  if (!options_.on_progress) return;
  const double now = elapsed_s();
  if (last_report_s_ >= 0 && now - last_report_s_ < 1.0) return;
  last_report_s_ = now;
  Progress p;
  p.phase = phase;
  p.fraction = fraction;
  p.simulated_time_s = simulated_s;
  p.eta_s = remaining_s(now, first_fraction_, overall_fraction);
  options_.on_progress(p);
}

}  // namespace granudamp
