#include "contact.hpp"

namespace granudamp {

PairConstants make_pair_constants(double E1, double nu1, double E2, double nu2, double alpha,
                                  double friction, double rolling_friction) {
  PairConstants p;
  p.E_star_Pa = 1.0 / ((1 - nu1 * nu1) / E1 + (1 - nu2 * nu2) / E2);
  p.G_star_Pa = 1.0 / (2 * (2 - nu1) * (1 + nu1) / E1 + 2 * (2 - nu2) * (1 + nu2) / E2);
  p.alpha = alpha;
  p.friction = friction;
  p.rolling_friction = rolling_friction;
  // The stiffnesses per unit sqrt(R*) (and sqrt(delta)), from the laws themselves.
  const double k_n_unit = Hertz::stiffness(p.E_star_Pa, 1.0);
  p.sqrt_normal_coefficient = std::sqrt(k_n_unit);
  p.tangential_damping_ratio = std::sqrt(Friction::stiffness(p.G_star_Pa, 1.0, 1.0) / k_n_unit);
  return p;
}

}  // namespace granudamp
