#include "restitution.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "engine/scene.hpp"

namespace granudamp {

double restitution_for_alpha(double alpha, NormalTension tension) {
  // Dimensionless impact (overlap x in units of (m* v^2/k_n)^(2/5), time in units of
  // that over v): x'' = -x^1.5 - alpha x^0.25 x', x(0) = 0, x'(0) = 1. RK4 with steps
  // graded towards tau = 0, where x^0.25 is singular in its derivative; the run ends
  // when the overlap closes (allow) or when the clipped force vanishes (clip: once zero
  // it cannot recover, so the separation speed is then final).
  const bool clip = tension == NormalTension::clip;
  auto accel = [&](double x, double u) {
    if (x <= 0) return 0.0;
    const double f = x * std::sqrt(x) + alpha * std::sqrt(std::sqrt(x)) * u;
    return clip ? -std::max(f, 0.0) : -f;
  };
  // Series start: x ~ tau, u ~ 1 - (4/5) alpha tau^(5/4) for tau << 1.
  double tau = 1e-10;
  double x = tau - alpha * (16.0 / 45.0) * std::pow(tau, 2.25);
  double u = 1 - 0.8 * alpha * std::pow(tau, 1.25);
  const double h_max = 1e-4;
  while (tau < 1e4) {
    const double h = std::min(h_max, 0.02 * tau);
    const double k1x = u, k1u = accel(x, u);
    const double k2x = u + 0.5 * h * k1u, k2u = accel(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
    const double k3x = u + 0.5 * h * k2u, k3u = accel(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
    const double k4x = u + h * k3u, k4u = accel(x + h * k3x, u + h * k3u);
    const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    tau += h;
    if (xn <= 0) {
      // Interpolate the speed at the instant the overlap closed.
      const double frac = x / (x - xn);
      return std::max(0.0, -(u + frac * (un - u)));
    }
    if (clip && un < 0) {
      const double f = xn * std::sqrt(xn) + alpha * std::sqrt(std::sqrt(xn)) * un;
      if (f <= 0) {
        const double f0 = x * std::sqrt(x) + alpha * std::sqrt(std::sqrt(x)) * u;
        const double frac = f0 > 0 ? f0 / (f0 - f) : 1.0;
        return -(u + frac * (un - u));
      }
    }
    x = xn;
    u = un;
  }
  return 0.0;  // the overlap never closes: fully plastic
}

double alpha_for_restitution(double restitution, NormalTension tension) {
  if (restitution >= 1.0) return 0.0;
  // Each answer costs some 60 impact integrations, and a run asks for the same few
  // several times (time-step bounds, each phase's world): remember them.
  static std::mutex mutex;
  static std::map<std::pair<double, NormalTension>, double> known;
  {
    const std::lock_guard lock(mutex);
    if (const auto it = known.find({restitution, tension}); it != known.end()) return it->second;
  }
  // restitution_for_alpha decreases monotonically in alpha: bisect.
  double lo = 0, hi = 1;
  while (restitution_for_alpha(hi, tension) > restitution && hi < 1e3) hi *= 2;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (restitution_for_alpha(mid, tension) > restitution ? lo : hi) = mid;
  }
  const double alpha = 0.5 * (lo + hi);
  const std::lock_guard lock(mutex);
  known.emplace(std::make_pair(restitution, tension), alpha);
  return alpha;
}

}  // namespace granudamp
