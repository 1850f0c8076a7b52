#include "steady_stop.hpp"

#include <algorithm>
#include <cmath>

namespace granudamp {

bool SteadyStop::add_window(double t_s, double level_dB) {
  t_s_.push_back(t_s);
  level_dB_.push_back(level_dB);
  const std::size_t n = level_dB_.size();
  if (n < 3) return false;
  // Three windows, not two: two windows agree by chance where the response pauses on its
  // way to the steady state (docs/accuracy.md, the 10-cycle 1 % rule 0.4 dB off).
  const auto [low, high] = std::minmax({level_dB_[n - 1], level_dB_[n - 2], level_dB_[n - 3]});
  // The trend: a least-squares slope over the windows of the second half of the time run
  // so far (at least the last three), long enough that the windows' own scatter does not
  // hide a creep. A big bed creeps towards its steady state (the paper scene: +0.04 dB
  // over the last 0.1 s of 0.5 s), slower per window than any useful tolerance, so
  // agreeing windows alone stop it far from the full run's answer; the slope carried on
  // to the end of the run bounds the rest of a creep that slows down (exponential or
  // logarithmic), not a jump still to come.
  std::size_t first = n - 3;
  while (first > 0 && t_s_[first - 1] >= 0.5 * t_s - 1e-12) --first;
  double mean_t = 0, mean_level = 0;
  for (std::size_t i = first; i < n; ++i) {
    mean_t += t_s_[i];
    mean_level += level_dB_[i];
  }
  mean_t /= static_cast<double>(n - first);
  mean_level /= static_cast<double>(n - first);
  double covariance = 0, variance = 0;
  for (std::size_t i = first; i < n; ++i) {
    covariance += (t_s_[i] - mean_t) * (level_dB_[i] - mean_level);
    variance += (t_s_[i] - mean_t) * (t_s_[i] - mean_t);
  }
  const double slope_dB_per_s = covariance / variance;
  projected_change_dB_ = std::abs(slope_dB_per_s) * std::max(0.0, duration_s_ - t_s);
  return t_s >= rule_.min_duration_s && high - low < rule_.tolerance_dB &&
         projected_change_dB_ < rule_.tolerance_dB;
}

}  // namespace granudamp
