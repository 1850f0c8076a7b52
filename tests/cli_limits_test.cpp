// `granudamp sweep` bounds a sweep's memory before it expands it (docs/reliability.md
// "Cost"), as the server does per request: the 337-byte sweep that once grew the
// CLI to 2.4 GB (max_jobs 1,000,000 and two 1,000-point axes) is refused at once.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "process.hpp"
#include "temp_dir_fixture.hpp"

namespace {

using granudamp::testing::Process;
using nlohmann::json;
using namespace std::chrono_literals;

class CliSweepLimit : public granudamp::testing::TempDirTest {
 protected:
  CliSweepLimit() : TempDirTest("granudamp_clilimit_", "store.sqlite") {}
  // The exit code of `granudamp sweep` on `sweep` with `extra` arguments.
  int sweep(const json& description, const std::vector<std::string>& extra = {}) {
    std::ofstream(dir_ / "sweep.json") << description.dump();
    std::vector<std::string> args = {"sweep", (dir_ / "sweep.json").string(), "--db", db_};
    args.insert(args.end(), extra.begin(), extra.end());
    Process p(args, dir_ / "out.txt", dir_ / "err.txt");
    return p.wait(120s);
  }
  std::string errors() const {
    std::ifstream in(dir_ / "err.txt");
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
};

json million_job_sweep() {
  return {
      {"name", "huge"},
      {"max_jobs", 1000000},
      {"scene",
       {{"kind", "damper"},
        {"excitation", {{"acceleration_m_s2", 1.0}, {"frequency_Hz", 230}}},
        {"granules", {{"count", 0}, {"restitution", 0.04}}}}},
      {"axes",
       {{{"path", "excitation.frequency_Hz"}, {"start", 80}, {"stop", 315}, {"num", 1000}},
        {{"path", "excitation.acceleration_m_s2"}, {"start", 0.5}, {"stop", 2}, {"num", 1000}}}}};
}

TEST_F(CliSweepLimit, AMillionJobSweepIsRefusedBeforeItIsExpanded) {
  EXPECT_EQ(sweep(million_job_sweep()), 2) << errors();
  EXPECT_NE(errors().find("/max_jobs"), std::string::npos) << errors();
  EXPECT_NE(errors().find("--max-jobs"), std::string::npos) << errors();
  // The largest child this test process has waited for so far, this one included: the
  // refusal takes what reading a small file takes (tens of MB), not the GBs of 10^6 jobs.
  rusage children{};
  getrusage(RUSAGE_CHILDREN, &children);
  const double peak_MB = static_cast<double>(children.ru_maxrss) / 1024;
  std::printf("[ figures ] largest child so far: %.0f MB resident\n", peak_MB);
  EXPECT_LT(peak_MB, 400.0) << "bound: far below the 2.4 GB the expansion once took";
  // Without max_jobs the default of 10,000 refuses it the same way, naming the axes.
  json without = million_job_sweep();
  without.erase("max_jobs");
  EXPECT_EQ(sweep(without), 2) << errors();
  EXPECT_NE(errors().find("/axes"), std::string::npos) << errors();
  // A limit of the command line's own is the bound too.
  json small = million_job_sweep();
  small["max_jobs"] = 20;
  small["axes"][0]["num"] = 5;
  small["axes"][1]["num"] = 5;
  EXPECT_EQ(sweep(small, {"--max-jobs", "10"}), 2) << errors();
  EXPECT_NE(errors().find("/max_jobs"), std::string::npos) << errors();
}

}  // namespace
