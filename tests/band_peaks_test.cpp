// `granudamp results --sweep N` of a sweep over frequency ends with the band's peaks
// (sweeper/sweeps/band_peaks.hpp): with granules, without, and with the bed as a rigid mass.
#include "sweeper/sweeps/band_peaks.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "description_fixtures.hpp"
#include "engine/rigid_mass.hpp"
#include "engine/simulate.hpp"
#include "process.hpp"
#include "results/store.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;

class BandPeaks : public granudamp::testing::TempDirTest {
 protected:
  BandPeaks() : TempDirTest("granudamp_band_peaks_", "band.sqlite") {}
};

// Two granule counts x three frequencies of the tiny DEM damper: two groups of three.
TEST_F(BandPeaks, EachGroupOfFrequenciesGetsItsPeaksWithAndWithoutGranulesAndAsRigidMass) {
  const json description = {
      {"name", "band"},
      {"scene", (fs::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "quick.json").string()},
      {"set", granudamp::testing::tiny_dem_set(0.02)},
      {"axes",
       {{{"path", "granules.count"}, {"values", {0, 4}}},
        {{"path", "excitation.frequency_Hz"}, {"values", {200, 230, 260}}}}}};
  const fs::path file = dir_ / "band.json";
  std::ofstream(file) << description.dump();
  granudamp::testing::Process sweep({"sweep", file.string(), "--db", db_}, dir_ / "out",
                                    dir_ / "err");
  ASSERT_EQ(sweep.wait(120s), 0);

  granudamp::results::Store store(db_);
  const auto peaks = granudamp::sweeper::band_peaks(store, 1);
  ASSERT_EQ(peaks.size(), 2u);
  granudamp::LinkSpec link;  // quick.json's link: Table 1 with the calibrated damping
  link.damping_Ns_per_m = 2676.485;
  for (const auto& peak : peaks) {
    EXPECT_EQ(peak.frequencies, 3);
    EXPECT_EQ(peak.band_start_Hz, 200);
    EXPECT_EQ(peak.band_stop_Hz, 260);
    ASSERT_EQ(peak.parameters.size(), 1u) << "named by the other axis only";
    EXPECT_EQ(peak.parameters[0].first, "granules.count");
    // The bare link's closed form peaks at its 230 Hz resonance (19.8 dB, docs/model.md).
    EXPECT_EQ(peak.bare_transmissibility_dB.frequency_Hz, 230);
    EXPECT_NEAR(peak.bare_transmissibility_dB.value_dB, 19.8, 0.005);
  }
  // No granules: all three are the closed form. Four granules: the rigid-mass peak is the
  // closed form's largest value with their mass over the three frequencies.
  EXPECT_EQ(peaks[0].transmissibility_dB.value_dB, peaks[0].bare_transmissibility_dB.value_dB);
  EXPECT_EQ(peaks[0].rigid_mass_transmissibility_dB.value_dB,
            peaks[0].bare_transmissibility_dB.value_dB);
  const double mass_kg =
      *store.results().result_scalar(store.queue().jobs(1)[3].job_id, "granule_mass_kg");
  double rigid = -1e9;
  for (double f : {200.0, 230.0, 260.0}) {
    rigid = std::max(rigid, granudamp::rigid_mass_transmissibility_dB(link, f, mass_kg));
  }
  EXPECT_NEAR(peaks[1].rigid_mass_transmissibility_dB.value_dB, rigid, 1e-12);

  granudamp::testing::Process results({"results", "--db", db_, "--sweep", "1"}, dir_ / "out",
                                      dir_ / "err");
  ASSERT_EQ(results.wait(60s), 0);
  std::ifstream in(dir_ / "out");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("Band peaks over excitation.frequency_Hz"), std::string::npos);
  EXPECT_NE(text.str().find("granules.count = 4: 3 frequencies, 200-260 Hz"), std::string::npos)
      << text.str();
  EXPECT_NE(text.str().find("without granules (bare)  19.8 dB at 230 Hz"), std::string::npos);
}

}  // namespace
