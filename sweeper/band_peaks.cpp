#include "sweeper/band_peaks.hpp"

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
  // Key: the job's scene with the frequency taken out (canonical JSON, so equal scenes
  // give equal text).
  std::map<std::string, BandPeak> groups;
  std::vector<std::string> order;
  // The group is named by the sweep's other axes (a job's parameters also hold the view's
  // standard columns, which are the same for the whole group).
  std::vector<std::string> axes;
  if (const auto sweep = store.queue().sweep(sweep_id)) {
    const nlohmann::json description =
        nlohmann::json::parse(sweep->description_json, nullptr, false);
    if (description.is_object() && description.contains("axes")) {
      for (const nlohmann::json& axis : description["axes"]) axes.push_back(axis.value("path", ""));
    }
  }
  for (const results::JobRecord& job : store.queue().jobs(sweep_id)) {
    if (job.status != results::JobStatus::succeeded) continue;
    nlohmann::json scene = nlohmann::json::parse(job.scene_json);
    if (scene.value("kind", "") != "damper") continue;
    scene["excitation"].erase("frequency_Hz");
    const std::string key = scene.dump();
    const auto t = store.results().result_scalar(job.job_id, "transmissibility_dB");
    const auto bare = store.results().result_scalar(job.job_id, "bare_transmissibility_dB");
    const auto rigid = store.results().result_scalar(job.job_id, "rigid_mass_transmissibility_dB");
    const auto f = store.results().result_scalar(job.job_id, "frequency_Hz");
    if (!t || !bare || !rigid || !f) continue;  // a result from before the split
    auto [it, added] = groups.try_emplace(key);
    BandPeak& peak = it->second;
    if (added) {
      order.push_back(key);
      for (const auto& parameter : store.queue().job_parameters(job.job_id)) {
        const bool swept = std::find(axes.begin(), axes.end(), parameter.first) != axes.end();
        if (swept && parameter.first != kFrequencyPath) peak.parameters.push_back(parameter);
      }
      peak.band_start_Hz = peak.band_stop_Hz = *f;
    }
    peak.band_start_Hz = std::min(peak.band_start_Hz, *f);
    peak.band_stop_Hz = std::max(peak.band_stop_Hz, *f);
    keep_larger(peak.transmissibility_dB, *t, *f, added);
    keep_larger(peak.bare_transmissibility_dB, *bare, *f, added);
    keep_larger(peak.rigid_mass_transmissibility_dB, *rigid, *f, added);
    ++peak.frequencies;
  }
  std::vector<BandPeak> peaks;
  for (const std::string& key : order) {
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
