#pragma once
// What optimisation.cpp (descriptions) and optimisation_run.cpp (the run) share. Not for
// use outside sweeper/.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "engine/io/scene_json.hpp"
#include "sweeper/optimise/optimisation.hpp"

namespace granudamp::sweeper {

// Every scalar name a damper's result.json can have ("damping_effect_dB",
// "energy.dissipated_friction_J", ...): what an objective or a constraint may name.
const std::set<std::string>& result_quantities();
// NLopt algorithms that take inequality constraints themselves; the others get the
// penalty of docs/optimise.md.
bool supports_inequality_constraints(const std::string& algorithm);
// The override that sets `variable` to `value` (number_override: integral values as
// integers).
io::Override design_override(const DesignVariable& variable, double value);
// The middle of the bounds: arithmetic for linear scale, geometric for log.
double middle(const DesignVariable& variable);

// The default algorithm's first phase, in unit coordinates (each variable's u in [0, 1]):
// a cell-centred grid of n points per variable, n^d at most half the search's budget (the
// evaluations not kept for the confirmation; n >= 2), or where even 2^d is more, a rank-1
// lattice of half that budget. `per_axis` is n (the lattice's levels).
struct Grid {
  std::vector<std::vector<double>> points;
  int per_axis = 2;
};
Grid default_grid(const Optimisation& optimisation);

// Two evaluations differ only when their objectives are further apart than this many
// combined standard uncertainties: 2, the coverage factor of the error bars (about 95 %
// for a normal difference; docs/accuracy.md "The error bar" measured 96 % coverage).
inline constexpr double kCoverageFactor = 2;
// Whether `a` is better than `b` (both minimised) by more than that: the one test of "told
// apart" for the run's promotion and polish and for the optimum set the document lists.
inline bool better_beyond_noise(double a, double u_a, double b, double u_b) {
  return b - a > kCoverageFactor * std::hypot(u_a, u_b);
}

// The name tables and progress give fidelity `f`: its name, or "the scene" without a ladder.
inline std::string fidelity_name(const Optimisation& o, int f) {
  return o.fidelities.empty() ? std::string("the scene")
                              : o.fidelities[static_cast<std::size_t>(f)].name;
}

// The result scalar that holds `quantity`'s standard uncertainty, where the result has one
// ("damping_effect_dB" -> "damping_effect_uncertainty_dB"), else nothing.
std::optional<std::string> uncertainty_quantity(const std::string& quantity);

// The jobs of one run of a design: one per frequency of the band (one without a band).
inline int jobs_per_run(const Optimisation& o) {
  return o.objective.band ? o.objective.band->num : 1;
}

// Band frequencies as sweeps lay out a range: equal differences, both ends exact,
// rounded to 12 significant digits.
inline std::vector<double> band_frequencies(const Band& band) {
  std::vector<double> f(static_cast<std::size_t>(band.num));
  for (int i = 0; i < band.num; ++i) {
    const double x = band.num == 1 ? band.start_Hz
                                   : band.start_Hz + (band.stop_Hz - band.start_Hz) * i /
                                                         static_cast<double>(band.num - 1);
    char text[32];
    std::snprintf(text, sizeof text, "%.12g", x);
    f[static_cast<std::size_t>(i)] = std::strtod(text, nullptr);
  }
  if (band.num > 1) f.back() = band.stop_Hz;
  return f;
}

}  // namespace granudamp::sweeper
