#pragma once
// The design-map suites' fixture (design_map_test.cpp, design_curve_fast_path_test.cpp): a
// tiny bed (four 6 mm granules of quick.json, 0.03 s a point) characterised once per suite
// on a 2 x 2 grid by a real `granudamp characterise --db --out`, each test starting from a
// copy of that store (map 1) and of the map file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "granudamp_command.hpp"
#include "temp_dir_fixture.hpp"

namespace granudamp::testing {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// quick.json made tiny: four granules, a short settle, 0.03 s of excitation a point.
inline const std::vector<std::string> kTinyBed = {
    "--set", "granules.count=4",           "--set", "numerics.duration_s=0.03",
    "--set", "numerics.settle_max_s=0.005", "--set", "numerics.steady_state_cycles=2"};
// 220 and 240 Hz around the scenes' 230 Hz; 2 and 20 m/s^2 around the ~10 m/s^2 the
// calibrated link reaches at 1 m/s^2 of base acceleration (19.8 dB bare).
inline const std::vector<std::string> kGrid = {"--frequencies", "220,240", "--accelerations", "2,20"};

inline std::vector<std::string> characterise_args(const std::string& db, const fs::path& out,
                                           std::vector<std::string> more = {}) {
  std::vector<std::string> args = {"characterise", kQuick.string()};
  args.insert(args.end(), kTinyBed.begin(), kTinyBed.end());
  args.insert(args.end(), kGrid.begin(), kGrid.end());
  if (!db.empty()) args.insert(args.end(), {"--db", db});
  if (!out.empty()) args.insert(args.end(), {"--out", out.string()});
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

inline std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// The map characterised once for the suite: a store holding it as map 1 and the same map
// as a file, both written by one `characterise --db --out`.
class DesignMaps : public TempDirTest {
 protected:
  DesignMaps() : TempDirTest("granudamp_design_maps_", "maps.sqlite") {}

  inline static fs::path shared_;
  inline static Finished first_;

  static void SetUpTestSuite() {
    shared_ = fs::temp_directory_path() / ("granudamp_design_maps_shared_" + std::to_string(getpid()));
    fs::remove_all(shared_);
    fs::create_directories(shared_);
    first_ = run_granudamp(
        characterise_args((shared_ / "maps.sqlite").string(), shared_ / "map.json"), shared_, 300s);
  }
  static void TearDownTestSuite() { fs::remove_all(shared_); }

  void SetUp() override {
    TempDirTest::SetUp();
    ASSERT_EQ(first_.exit_code, 0) << first_.err;
    fs::copy_file(shared_ / "maps.sqlite", db_);  // the process closed it: no -wal left
    fs::copy_file(shared_ / "map.json", dir_ / "map.json");
  }

  Finished granudamp(const std::vector<std::string>& args) {
    return run_granudamp(args, dir_, 300s);
  }
  // `predict` of quick.json with `more`, from the stored map `id` or from the map file.
  Finished predict_stored(const std::string& id, std::vector<std::string> more = {}) {
    std::vector<std::string> args = {"predict", "--db", db_, "--map", id, "--scene", kQuick.string()};
    args.insert(args.end(), more.begin(), more.end());
    return granudamp(args);
  }
  Finished predict_file(std::vector<std::string> more = {}) {
    std::vector<std::string> args = {"predict", kQuick.string(), "--map", (dir_ / "map.json").string()};
    args.insert(args.end(), more.begin(), more.end());
    return granudamp(args);
  }
};


}  // namespace granudamp::testing
