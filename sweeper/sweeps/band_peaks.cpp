#include "sweeper/sweeps/band_peaks.hpp"

#include <algorithm>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

namespace granudamp::sweeper {
namespace {

constexpr const char* kFrequencyPath = "excitation.frequency_Hz";

// 6 significant digits, as `granudamp results` prints its table.
std::string short_text(double value) {
  std::ostringstream out;
  out << std::setprecision(6) << value;
  return out.str();
}

void keep_larger(PeakValue& peak, double value_dB, double frequency_Hz, bool first) {
  if (first || value_dB > peak.value_dB) peak = {value_dB, frequency_Hz};
}

}  // namespace

std::vector<BandPeak> band_peaks(results::Store& store, std::int64_t sweep_id) {
  // A group: the jobs whose scenes differ in nothing but frequency, which in one sweep are
  // those with the same values of the other axes and the same repeat (the seed). Read
  // with the store's one reader of a sweep (results/store_sweep_columns.cpp), typed.
  std::vector<std::string> axes;
  if (const auto sweep = store.queue().sweep(sweep_id)) {
    const nlohmann::json description =
        nlohmann::json::parse(sweep->description_json, nullptr, false);
    if (description.is_object() && description.contains("axes")) {
      for (const nlohmann::json& axis : description["axes"]) axes.push_back(axis.value("path", ""));
    }
  }
  if (std::find(axes.begin(), axes.end(), kFrequencyPath) == axes.end()) return {};
  const results::SweepColumns c =
      store.results().sweep_columns(sweep_id, {"transmissibility_dB", "bare_transmissibility_dB",
                                               "rigid_mass_transmissibility_dB", "frequency_Hz"});
  const auto& t = c.scalars[0].second;
  const auto& bare = c.scalars[1].second;
  const auto& rigid = c.scalars[2].second;
  const auto& f = c.scalars[3].second;
  std::vector<std::size_t> others;  // the parameters of the other axes, in axis order
  for (const std::string& axis : axes) {
    for (std::size_t p = 0; p < c.parameters.size(); ++p) {
      if (c.parameters[p].first == axis && axis != kFrequencyPath) others.push_back(p);
    }
  }
  std::map<std::vector<double>, BandPeak> groups;
  std::vector<std::vector<double>> order;
  for (std::size_t j = 0; j < c.job_id.size(); ++j) {
    if (c.status[j] != "succeeded") continue;
    if (!t[j] || !bare[j] || !rigid[j] || !f[j])
      continue;  // a particle scene, or a result
                 // from before the split
    std::vector<double> key = {static_cast<double>(c.repeat[j])};
    for (const std::size_t p : others) key.push_back(c.parameters[p].second[j].value_or(0));
    auto [it, added] = groups.try_emplace(key);
    BandPeak& peak = it->second;
    if (added) {
      order.push_back(key);
      for (const std::size_t p : others) {
        if (c.parameters[p].second[j])
          peak.parameters.emplace_back(c.parameters[p].first, *c.parameters[p].second[j]);
      }
      peak.band_start_Hz = peak.band_stop_Hz = *f[j];
    }
    peak.band_start_Hz = std::min(peak.band_start_Hz, *f[j]);
    peak.band_stop_Hz = std::max(peak.band_stop_Hz, *f[j]);
    keep_larger(peak.transmissibility_dB, *t[j], *f[j], added);
    keep_larger(peak.bare_transmissibility_dB, *bare[j], *f[j], added);
    keep_larger(peak.rigid_mass_transmissibility_dB, *rigid[j], *f[j], added);
    ++peak.frequencies;
  }
  std::vector<BandPeak> peaks;
  for (const std::vector<double>& key : order) {
    if (groups[key].frequencies >= 2) peaks.push_back(groups[key]);
  }
  return peaks;
}

nlohmann::json band_peaks_json(const std::vector<BandPeak>& peaks) {
  auto value = [](const PeakValue& v) {
    return nlohmann::json{{"value_dB", v.value_dB}, {"frequency_Hz", v.frequency_Hz}};
  };
  nlohmann::json out = nlohmann::json::array();
  for (const BandPeak& p : peaks) {
    nlohmann::json parameters = nlohmann::json::object();
    for (const auto& [path, v] : p.parameters) parameters[path] = v;
    out.push_back({{"parameters", parameters},
                   {"frequencies", p.frequencies},
                   {"band_start_Hz", p.band_start_Hz},
                   {"band_stop_Hz", p.band_stop_Hz},
                   {"transmissibility_dB", value(p.transmissibility_dB)},
                   {"bare_transmissibility_dB", value(p.bare_transmissibility_dB)},
                   {"rigid_mass_transmissibility_dB", value(p.rigid_mass_transmissibility_dB)}});
  }
  return out;
}

std::string band_peaks_text(const std::vector<BandPeak>& peaks) {
  if (peaks.empty()) return "";
  std::ostringstream out;
  out << "\nBand peaks over " << kFrequencyPath
      << " (largest transmissibility over the swept frequencies):\n";
  for (const BandPeak& p : peaks) {
    out << "  ";
    if (p.parameters.empty()) out << "all jobs";
    for (std::size_t i = 0; i < p.parameters.size(); ++i) {
      out << (i ? ", " : "") << p.parameters[i].first << " = "
          << short_text(p.parameters[i].second);
    }
    out << ": " << p.frequencies << " frequencies, " << short_text(p.band_start_Hz) << "-"
        << short_text(p.band_stop_Hz) << " Hz\n";
    auto line = [&](const char* name, const PeakValue& v) {
      out << "    " << name << " " << short_text(v.value_dB) << " dB at "
          << short_text(v.frequency_Hz) << " Hz\n";
    };
    line("with granules (DEM)     ", p.transmissibility_dB);
    line("without granules (bare) ", p.bare_transmissibility_dB);
    line("bed as rigid mass       ", p.rigid_mass_transmissibility_dB);
  }
  return out.str();
}

}  // namespace granudamp::sweeper
