#pragma once
// Design curves (docs/design-curves.md): a bed characterised once on the prescribed rig by
// its complex apparent mass M(f, A), then any link and excitation answered by the link's
// closed form carrying that mass, without another DEM run.
#include <cmath>
#include <complex>
#include <functional>
#include <vector>

#include "scene.hpp"
#include "simulate.hpp"

namespace granudamp {

// The bed's apparent mass on a grid of drive frequencies (Hz) and link acceleration
// amplitudes (m/s^2): M = F / (w^2 Z), F the axial force the granules exert on the link,
// Z its displacement phasor (docs/results.md "Mass and dissipation"): real part in phase
// with the link, minus the imaginary part the dissipative mass. A bed moving rigidly with
// the link has M = its mass.
class ApparentMassMap {
 public:
  // `mass_kg` and `uncertainty_kg` hold one entry per (frequency, acceleration), frequency
  // major: index i * accelerations.size() + j. Both axes strictly increasing, A > 0.
  ApparentMassMap(std::vector<double> frequencies_Hz, std::vector<double> accelerations_m_s2,
                  std::vector<std::complex<double>> mass_kg, std::vector<double> uncertainty_kg);

  // M at (f, A), interpolated linearly in f and linearly in ln A between the grid's
  // neighbours (bilinear on that plane). Throws Error (refused) at /excitation/frequency_Hz
  // or /excitation/acceleration_m_s2 outside the grid, naming its range: a map is never
  // extrapolated.
  std::complex<double> mass_kg(double frequency_Hz, double acceleration_m_s2) const;
  // The same interpolation of the grid's uncertainties (kg, on |M|).
  double uncertainty_kg(double frequency_Hz, double acceleration_m_s2) const;

  const std::vector<double>& frequencies_Hz() const { return frequencies_Hz_; }
  const std::vector<double>& accelerations_m_s2() const { return accelerations_m_s2_; }
  std::complex<double> at(std::size_t frequency, std::size_t acceleration) const {
    return mass_kg_[frequency * accelerations_m_s2_.size() + acceleration];
  }
  double uncertainty_at(std::size_t frequency, std::size_t acceleration) const {
    return uncertainty_kg_[frequency * accelerations_m_s2_.size() + acceleration];
  }

 private:
  template <class T>
  T interpolate(const std::vector<T>& values, double frequency_Hz, double acceleration_m_s2) const;
  std::vector<double> frequencies_Hz_, accelerations_m_s2_;
  std::vector<std::complex<double>> mass_kg_;
  std::vector<double> uncertainty_kg_;
};

// One solution of the coupled link with the map's bed: the amplitude fixed point
// |Z1| -> A = w^2 |Z1| -> M(f, A) -> Z1 of the link's closed form.
struct LinkPrediction {
  double link_amplitude_m = 0;
  double link_acceleration_m_s2 = 0;
  double transmissibility_dB = 0;
  double damping_effect_dB = 0;
  double contact_force_amplitude_N = 0;  // |M| w^2 |Z1|
  std::complex<double> apparent_mass_kg;
  // Whether the fixed point attracts: the link amplitude the closed form gives grows
  // slower than the amplitude put in (slope < 1). The middle branch of a jump does not.
  bool stable = true;
};

// Every branch of the base-excited or two-isolator link of `link` driven by `excitation`
// and carrying the map's bed, in order of link amplitude. Refused (Error) for the
// prescribed model, for a frequency outside the map, and when no branch has its link
// acceleration inside the map's range (naming the range and on which side it fell).
std::vector<LinkPrediction> predict_link(const LinkSpec& link, const ExcitationSpec& excitation,
                                         const ApparentMassMap& map);

// The closed form itself: the link's displacement phasor per unit base displacement with
// a complex mass moving with it (docs/design-curves.md "The closed form"):
//   base-excited  (k + i w c) / (k + i w c - (m0 + M) w^2)
//   two-isolator  (k + i w c) / (2 (k + i w c) - (m0 + M) w^2)
std::complex<double> link_response(const LinkSpec& link, double frequency_Hz,
                                   std::complex<double> mass_kg);

// Characterising a bed: the scene's bed on the prescribed rig at each (frequency,
// acceleration) of the grid, one settled bed for all. Each point an independent run from
// it (so the points do not depend on their order), or, with `continuation`, one continuous
// run through the grid (docs/design-curves.md "Continuation"): for each frequency in
// turn, the accelerations stepped up and then down again, each step a run from the bed as
// the step before left it (run_damper_from's `left`), held for the scene's duration or
// until its numerics.stop rule finds it steady. The map takes the way up (a coupled run
// rings up to its amplitude from below); the way down measures the hysteresis. `on_point`
// (may be empty) is told each point as it is measured: index, of how many.
struct CharacteriseGrid {
  std::vector<double> frequencies_Hz, accelerations_m_s2;
  bool continuation = false;
  // Continuation: how long each step after the first is held (s; 0: the scene's duration,
  // as the first). The first step takes the settled bed to its shaken state, which takes
  // as long as an independent point; a bed already shaken needs less.
  double step_s = 0;
};
struct CharacterisedPoint {
  double frequency_Hz = 0, acceleration_m_s2 = 0;
  std::complex<double> mass_kg;
  double uncertainty_kg = 0;  // |M over the last window - M over the one before|
  // Continuation: |M stepping down - M stepping up| at this point; NaN where it is visited
  // once (the top acceleration, or every point of independent runs).
  double hysteresis_kg = std::nan("");
  DamperResult result;        // the rig run (series dropped); continuation: the way up
};
struct Characterisation {
  std::vector<CharacterisedPoint> points;  // frequency major, as the map
  bool continuation = false;               // as the grid asked
  double step_s = 0;                       // as the grid asked
  double excitation_s = 0;                 // simulated rig excitation of every run, summed
  SettleReport settle;
  double wall_time_s = 0;
  ApparentMassMap map() const;
};
Characterisation characterise_bed(
    const DamperScene& scene, const CharacteriseGrid& grid, const RunOptions& options = {},
    const std::function<void(std::size_t, std::size_t, const CharacterisedPoint&)>& on_point = {});

}  // namespace granudamp
