#include "restitution.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <tuple>

#include "engine/scene.hpp"

namespace granudamp {

double restitution_for_alpha(double alpha, NormalTension tension, double p) {
  // Dimensionless impact (overlap x in units of (m* v^2/k)^(1/(p+1)), time in units of
  // that over v): x'' = -x^p - alpha x^q x', q = (p-1)/2, x(0) = 0, x'(0) = 1. RK4 with
  // steps graded towards tau = 0, where x^q is singular in its derivative (Hertz: x^0.25);
  // the run ends when the overlap closes (allow) or when the clipped force vanishes (clip:
  // once zero it cannot recover, so the separation speed is then final).
  const bool clip = tension == NormalTension::clip;
  const bool hertz = p == 1.5;  // the roots, not pow, on the engine's own law
  const double q = (p - 1) / 2;
  auto force = [&](double x, double u) {
    if (hertz) return x * std::sqrt(x) + alpha * std::sqrt(std::sqrt(x)) * u;
    return std::pow(x, p) + alpha * std::pow(x, q) * u;
  };
  auto accel = [&](double x, double u) {
    if (x <= 0) return 0.0;
    const double f = force(x, u);
    return clip ? -std::max(f, 0.0) : -f;
  };
  // Series start for tau << 1: x ~ tau, u ~ 1 - alpha tau^(q+1) / (q+1), so
  // x ~ tau - alpha tau^(q+2) / ((q+1)(q+2)) (Hertz: (4/5) tau^(5/4) and (16/45) tau^(9/4)).
  double tau = 1e-10;
  double x = tau - alpha / ((q + 1) * (q + 2)) * std::pow(tau, q + 2);
  double u = 1 - alpha / (q + 1) * std::pow(tau, q + 1);
  const double h_max = 1e-4;
  // The step that would cross the end of the contact is retried at half its size until
  // it is below kEndStep: the law's force stops there (at x = 0, or where the clipped force
  // vanishes), and an RK4 stage taken beyond it would see no force — for a law whose
  // dashpot is finite at x = 0 (the linear spring: alpha x') that cut costs the separation
  // speed h |x''|, 1e-5 at h = 1e-4; at 1e-12 it is below rounding.
  constexpr double kEndStep = 1e-12;
  double h_end = 0;  // > 0: the step near the end of the contact
  while (tau < 1e4) {
    const double h = h_end > 0 ? h_end : std::min(h_max, 0.02 * tau);
    const double k1x = u, k1u = accel(x, u);
    const double k2x = u + 0.5 * h * k1u, k2u = accel(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
    const double k3x = u + 0.5 * h * k2u, k3u = accel(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
    const double k4x = u + h * k3u, k4u = accel(x + h * k3x, u + h * k3u);
    const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    const bool closes = xn <= 0;
    const bool releases = clip && un < 0 && force(xn, un) <= 0;
    if ((closes || releases) && h > kEndStep) {
      h_end = 0.5 * h;
      continue;
    }
    tau += h;
    if (closes) {
      // Interpolate the speed at the instant the overlap closed.
      const double frac = x / (x - xn);
      return std::max(0.0, -(u + frac * (un - u)));
    }
    if (releases) {
      const double f = force(xn, un);
      const double f0 = force(x, u);
      const double frac = f0 > 0 ? f0 / (f0 - f) : 1.0;
      return -(u + frac * (un - u));
    }
    x = xn;
    u = un;
    // An overdamped impact (the linear spring with alpha >= 2) creeps back to x = 0 and
    // never separates: once the energy left, (1/2) u^2 + x^(p+1)/(p+1) against the
    // impact's 1/2, is below 1e-14, no separation can be faster than 1.5e-7.
    if (u < 0 && 0.5 * u * u + std::pow(x, p + 1) / (p + 1) < 0.5e-14) return 0.0;
  }
  return 0.0;  // the overlap never closes: fully plastic
}

double alpha_for_restitution(double restitution, NormalTension tension, double p) {
  if (restitution >= 1.0) return 0.0;
  // Each answer costs some 60 impact integrations, and a run asks for the same few
  // several times (time-step bounds, each phase's world): remember them.
  static std::mutex mutex;
  static std::map<std::tuple<double, NormalTension, double>, double> known;
  {
    const std::lock_guard lock(mutex);
    if (const auto it = known.find({restitution, tension, p}); it != known.end()) return it->second;
  }
  // restitution_for_alpha decreases monotonically in alpha: bisect.
  double lo = 0, hi = 1;
  while (restitution_for_alpha(hi, tension, p) > restitution && hi < 1e3) hi *= 2;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (restitution_for_alpha(mid, tension, p) > restitution ? lo : hi) = mid;
  }
  const double alpha = 0.5 * (lo + hi);
  const std::lock_guard lock(mutex);
  known.emplace(std::make_tuple(restitution, tension, p), alpha);
  return alpha;
}

}  // namespace granudamp
