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
  // The roots of the stiffness coefficients, from the laws themselves.
  Hertz::prepare(p);
  Friction::prepare(p);
  return p;
}

}  // namespace granudamp
