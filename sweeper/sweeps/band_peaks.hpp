#pragma once
// The band's peak transmissibility of a sweep over excitation frequency (docs/sweeps.md
// "Band peaks"): with granules (the DEM), without (the bare link's closed form) and with
// the bed as a rigid mass (engine/rigid_mass.hpp), each the largest over the swept
// frequencies of one group of jobs that differ in nothing but frequency.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "results/store.hpp"

namespace granudamp::sweeper {

struct PeakValue {
  double value_dB = 0;
  double frequency_Hz = 0;
};

struct BandPeak {
  // The group's other swept parameters (path, value), in the sweep's axis order.
  std::vector<std::pair<std::string, double>> parameters;
  int frequencies = 0;  // succeeded jobs in the group (one per swept frequency)
  double band_start_Hz = 0, band_stop_Hz = 0;
  PeakValue transmissibility_dB, bare_transmissibility_dB, rigid_mass_transmissibility_dB;
};

// One entry per group of the sweep's succeeded damper jobs whose scenes are the same but
// for excitation.frequency_Hz and that cover at least two frequencies; empty for a sweep
// without a frequency axis.
std::vector<BandPeak> band_peaks(results::Store& store, std::int64_t sweep_id);

// The peaks as a JSON array for the HTTP API's results (docs/sweeps.md "Band peaks"): one
// object per group with `parameters` (path -> value), `frequencies`, `band_start_Hz`,
// `band_stop_Hz`, and `transmissibility_dB`, `bare_transmissibility_dB`,
// `rigid_mass_transmissibility_dB`, each {"value_dB", "frequency_Hz"}.
nlohmann::json band_peaks_json(const std::vector<BandPeak>& peaks);

// The peaks as text lines for `granudamp results` ("" when there are none).
std::string band_peaks_text(const std::vector<BandPeak>& peaks);

}  // namespace granudamp::sweeper
