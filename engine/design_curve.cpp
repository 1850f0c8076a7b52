#include "design_curve.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "error.hpp"
#include "run_setup.hpp"

namespace granudamp {
namespace {

std::string range_text(const std::vector<double>& axis, const char* unit) {
  return "[" + number_text(axis.front()) + ", " + number_text(axis.back()) + "] " + unit;
}

// The grid cell of x on a strictly increasing axis and the weight of its upper end, where
// `coordinate` maps values onto the line interpolated on (identity or ln). A one-point axis
// answers only its own value.
std::pair<std::size_t, double> cell(const std::vector<double>& axis, double x, double (*coordinate)(double),
                                    const char* pointer, const char* what, const char* unit) {
  const double tolerance = 1e-9 * std::max(1.0, std::abs(x));
  if (!(x >= axis.front() - tolerance && x <= axis.back() + tolerance)) {
    throw Error(ErrorKind::refused, pointer,
                std::string(what) + " " + number_text(x) + " " + unit + " is outside the map's " +
                    range_text(axis, unit),
                "a value within the map's range (a map is never extrapolated), or a map "
                "characterised over a wider grid");
  }
  if (axis.size() == 1) return {0, 0.0};
  const auto upper = std::upper_bound(axis.begin(), axis.end(), x);
  const std::size_t i = std::min<std::size_t>(
      axis.size() - 2, static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, upper - axis.begin() - 1)));
  const double weight =
      (coordinate(x) - coordinate(axis[i])) / (coordinate(axis[i + 1]) - coordinate(axis[i]));
  return {i, std::clamp(weight, 0.0, 1.0)};
}

double identity(double x) { return x; }
double natural_log(double x) { return std::log(x); }

void check_axis(const std::vector<double>& axis, const char* name, bool positive) {
  if (axis.empty()) throw Error(ErrorKind::refused, name, "is empty", "at least one value");
  for (std::size_t i = 0; i < axis.size(); ++i) {
    if (!std::isfinite(axis[i]) || (positive && !(axis[i] > 0)) || (i > 0 && !(axis[i] > axis[i - 1]))) {
      throw Error(ErrorKind::refused, name, "is not strictly increasing positive finite numbers",
                  "finite numbers > 0 in increasing order, each once");
    }
  }
}

}  // namespace

ApparentMassMap::ApparentMassMap(std::vector<double> frequencies_Hz,
                                 std::vector<double> accelerations_m_s2,
                                 std::vector<std::complex<double>> mass_kg,
                                 std::vector<double> uncertainty_kg)
    : frequencies_Hz_(std::move(frequencies_Hz)),
      accelerations_m_s2_(std::move(accelerations_m_s2)),
      mass_kg_(std::move(mass_kg)),
      uncertainty_kg_(std::move(uncertainty_kg)) {
  check_axis(frequencies_Hz_, "/frequencies_Hz", true);
  check_axis(accelerations_m_s2_, "/accelerations_m_s2", true);
  const std::size_t n = frequencies_Hz_.size() * accelerations_m_s2_.size();
  if (mass_kg_.size() != n || uncertainty_kg_.size() != n) {
    throw Error(ErrorKind::refused, "/points",
                "holds " + std::to_string(mass_kg_.size()) + " points for a grid of " +
                    std::to_string(n),
                "one point per (frequency, acceleration) of the grid");
  }
}

template <class T>
T ApparentMassMap::interpolate(const std::vector<T>& values, double frequency_Hz,
                               double acceleration_m_s2) const {
  const auto [i, wf] = cell(frequencies_Hz_, frequency_Hz, identity, "/excitation/frequency_Hz",
                            "the frequency", "Hz");
  const auto [j, wa] = cell(accelerations_m_s2_, acceleration_m_s2, natural_log,
                            "/excitation/acceleration_m_s2", "the link acceleration", "m/s^2");
  const std::size_t na = accelerations_m_s2_.size();
  const std::size_t i1 = std::min(i + 1, frequencies_Hz_.size() - 1);
  const std::size_t j1 = std::min(j + 1, na - 1);
  const T low = values[i * na + j] * (1 - wa) + values[i * na + j1] * wa;
  const T high = values[i1 * na + j] * (1 - wa) + values[i1 * na + j1] * wa;
  return low * (1 - wf) + high * wf;
}

std::complex<double> ApparentMassMap::mass_kg(double frequency_Hz, double acceleration_m_s2) const {
  return interpolate(mass_kg_, frequency_Hz, acceleration_m_s2);
}

double ApparentMassMap::uncertainty_kg(double frequency_Hz, double acceleration_m_s2) const {
  return interpolate(uncertainty_kg_, frequency_Hz, acceleration_m_s2);
}

std::complex<double> link_response(const LinkSpec& link, double frequency_Hz,
                                   std::complex<double> mass_kg) {
  const double w = 2 * std::numbers::pi * frequency_Hz;
  const std::complex<double> isolator(link.stiffness_N_per_m, link.damping_Ns_per_m * w);
  const double n = link.model == LinkModel::two_isolator ? 2.0 : 1.0;
  return isolator / (n * isolator - (link.mass_kg + mass_kg) * w * w);
}

std::vector<LinkPrediction> predict_link(const LinkSpec& link, const ExcitationSpec& excitation,
                                         const ApparentMassMap& map) {
  if (link.model == LinkModel::prescribed) {
    throw Error(ErrorKind::refused, "/link/model",
                "the prescribed rig has no link to predict (z1 = z2)",
                "\"base-excited\" or \"two-isolator\"");
  }
  const double f = excitation.frequency_Hz;
  const double w = excitation.angular_frequency_rad_s();
  const double base_m = excitation.displacement_amplitude_m();
  // Checks the frequency before any search, so its refusal is the one a user sees.
  map.mass_kg(f, map.accelerations_m_s2().front());
  const double bare_dB = 20 * std::log10(std::abs(link_response(link, f, 0.0)));

  // The fixed point in the link's amplitude a: g(a) = |H(M(f, w^2 a))| base - a = 0, on
  // the map's range of accelerations. A scan on a log grid brackets every sign change
  // (a branch), each then refined by bisection: robust where the map is only piecewise
  // smooth, and it finds every branch, which Newton's method from one start would not.
  // The scan's resolution (1,000 points a decade, at most 20,000) misses only a pair of
  // branches closer than 0.2 % in amplitude: a jump that small is below any map's error.
  const double a_low = map.accelerations_m_s2().front() / (w * w);
  const double a_high = map.accelerations_m_s2().back() / (w * w);
  auto g = [&](double a) {
    return std::abs(link_response(link, f, map.mass_kg(f, w * w * a))) * base_m - a;
  };
  std::vector<LinkPrediction> branches;
  auto add_branch = [&](double a) {
    LinkPrediction p;
    p.link_amplitude_m = a;
    p.link_acceleration_m_s2 = w * w * a;
    p.apparent_mass_kg = map.mass_kg(f, p.link_acceleration_m_s2);
    p.transmissibility_dB = 20 * std::log10(a / base_m);
    p.damping_effect_dB = bare_dB - p.transmissibility_dB;
    p.contact_force_amplitude_N = std::abs(p.apparent_mass_kg) * w * w * a;
    const double h = 1e-6 * a;
    const double lo = std::max(a_low, a - h), hi = std::min(a_high, a + h);
    p.stable = hi > lo ? (g(hi) - g(lo)) / (hi - lo) < 0 : true;
    branches.push_back(p);
  };
  if (a_high <= a_low * (1 + 1e-12)) {
    // One acceleration: a branch only if the closed form lands on it.
    if (std::abs(g(a_low)) <= 1e-9 * a_low) add_branch(a_low);
  } else {
    const double decades = std::log10(a_high / a_low);
    const int n = std::clamp(static_cast<int>(std::ceil(1000 * decades)), 2, 20000);
    double a0 = a_low, g0 = g(a0);
    if (g0 == 0) add_branch(a0);
    for (int k = 1; k <= n; ++k) {
      const double a1 = k == n ? a_high : a_low * std::pow(a_high / a_low, static_cast<double>(k) / n);
      const double g1 = g(a1);
      if (g1 == 0) {
        add_branch(a1);
      } else if ((g0 < 0) != (g1 < 0) && g0 != 0) {
        double lo = a0, hi = a1, glo = g0;
        for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {
          const double mid = 0.5 * (lo + hi);
          const double gm = g(mid);
          if ((gm < 0) == (glo < 0)) {
            lo = mid;
            glo = gm;
          } else {
            hi = mid;
          }
        }
        add_branch(0.5 * (lo + hi));
      }
      a0 = a1;
      g0 = g1;
    }
  }
  if (branches.empty()) {
    // g > 0 at the top of the range: the link moves more than the map was measured for.
    const bool above = g(a_high) > 0;
    throw Error(ErrorKind::refused, "/excitation/acceleration_m_s2",
                std::string("the coupled link would accelerate ") + (above ? "above" : "below") +
                    " the map's range of link accelerations " +
                    range_text(map.accelerations_m_s2(), "m/s^2") + " at " + number_text(f) + " Hz",
                "an excitation whose link acceleration falls within the map's range, or a map "
                "characterised " + std::string(above ? "to higher" : "from lower") +
                    " accelerations");
  }
  return branches;
}

ApparentMassMap Characterisation::map() const {
  std::vector<double> frequencies, accelerations;
  for (const CharacterisedPoint& p : points) {
    if (std::find(frequencies.begin(), frequencies.end(), p.frequency_Hz) == frequencies.end())
      frequencies.push_back(p.frequency_Hz);
    if (std::find(accelerations.begin(), accelerations.end(), p.acceleration_m_s2) == accelerations.end())
      accelerations.push_back(p.acceleration_m_s2);
  }
  std::vector<std::complex<double>> mass;
  std::vector<double> uncertainty;
  for (const CharacterisedPoint& p : points) {
    mass.push_back(p.mass_kg);
    uncertainty.push_back(p.uncertainty_kg);
  }
  return ApparentMassMap(frequencies, accelerations, mass, uncertainty);
}

Characterisation characterise_bed(
    const DamperScene& scene, const CharacteriseGrid& grid, const RunOptions& options,
    const std::function<void(std::size_t, std::size_t, const CharacterisedPoint&)>& on_point) {
  check_axis(grid.frequencies_Hz, "/frequencies_Hz", true);
  check_axis(grid.accelerations_m_s2, "/accelerations_m_s2", true);
  if (!(grid.step_s >= 0) || (grid.step_s > 0 && !grid.continuation)) {
    throw Error(ErrorKind::refused, "/step_s",
                "a step of " + std::to_string(grid.step_s) + " s" +
                    (grid.continuation ? "" : " without continuation"),
                "0 (each step as long as the scene's duration) or a positive time, with continuation");
  }
  DamperScene rig = scene;
  rig.link.model = LinkModel::prescribed;
  Characterisation c;
  c.continuation = grid.continuation;
  c.step_s = grid.step_s;
  const SettledBed settled = settle_damper(rig, options);
  c.settle = settled.settle;
  c.wall_time_s = settled.wall_time_s;
  const std::size_t per_frequency = grid.accelerations_m_s2.size();
  const std::size_t total = grid.frequencies_Hz.size() * per_frequency;
  // One step of the rig at (f, A) from `from`; with `left`, where it leaves the bed.
  // A continuation's steps after its first are held for step_s, where given.
  bool first_step = true;
  auto measure = [&](double f, double A, const SettledBed& from, SettledBed* left) {
    DamperScene point = rig;
    if (left != nullptr && !first_step && grid.step_s > 0) point.numerics.duration_s = grid.step_s;
    first_step = false;
    point.excitation.frequency_Hz = f;
    point.excitation.acceleration_m_s2 = A;
    point.excitation.amplitude_m.reset();
    CharacterisedPoint p;
    p.frequency_Hz = f;
    p.acceleration_m_s2 = A;
    p.result = run_damper_from(point, from, options, left);
    p.mass_kg = std::polar(p.result.apparent_mass_kg.value_or(0.0),
                           p.result.apparent_mass_phase_deg.value_or(0.0) * std::numbers::pi / 180);
    // The window-to-window spread (NaN where the run holds only one window: unknown,
    // not zero).
    p.uncertainty_kg = p.result.apparent_mass_spread_kg.value_or(std::nan(""));
    c.wall_time_s += p.result.stats.wall_time_s;
    c.excitation_s += p.result.stop.time_s;
    p.result.series.clear();
    p.result.series.shrink_to_fit();
    return p;
  };
  SettledBed bed = settled;  // continuation: the bed as the last step left it
  for (double f : grid.frequencies_Hz) {
    const std::size_t first = c.points.size();
    for (double A : grid.accelerations_m_s2) {
      if (!grid.continuation) {
        c.points.push_back(measure(f, A, settled, nullptr));
      } else {
        SettledBed next;
        c.points.push_back(measure(f, A, bed, &next));
        bed = std::move(next);
      }
      if (on_point) on_point(c.points.size() - 1, total, c.points.back());
    }
    if (!grid.continuation) continue;
    // Back down to the lowest acceleration, where the next frequency begins.
    for (std::size_t j = per_frequency - 1; j-- > 0;) {
      CharacterisedPoint& up = c.points[first + j];
      SettledBed next;
      const CharacterisedPoint down = measure(f, up.acceleration_m_s2, bed, &next);
      bed = std::move(next);
      up.hysteresis_kg = std::abs(down.mass_kg - up.mass_kg);
    }
  }
  return c;
}

}  // namespace granudamp
