// The results store on a disk that cannot be written: `granudamp results` still reads it,
// and a command that must write says so with its own exit code (3), not the failed-jobs
// code (1). The disk is a real tmpfs, remounted read-only; the test needs root (CI runs
// as root) and is skipped, saying why, where mounting is not allowed.
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "description_fixtures.hpp"
#include "tmpfs_fixture.hpp"

namespace {

namespace fs = std::filesystem;

class StoreOnReadOnlyDisk : public granudamp::testing::TmpfsTest {
 protected:
  StoreOnReadOnlyDisk() : TmpfsTest("granudamp_rodisk_", "size=8m") {}
  void SetUp() override {
    TmpfsTest::SetUp();
    if (IsSkipped()) return;
    const nlohmann::json sweep = granudamp::testing::zero_granule_sweep("ro", {100, 200, 300});
    std::ofstream(dir_ / "sweep.json") << sweep.dump();
    ASSERT_EQ(run({"sweep", (dir_ / "sweep.json").string(), "--db", db_}), 0) << output();
    ASSERT_EQ(::mount("tmpfs", disk_.c_str(), "tmpfs", MS_REMOUNT | MS_RDONLY, options_.c_str()), 0)
        << std::strerror(errno);
  }
};

// It once failed: opening wrote `PRAGMA journal_mode = WAL` into the file.
TEST_F(StoreOnReadOnlyDisk, ResultsAreReadFromIt) {
  ASSERT_EQ(run({"results", "--db", db_, "--format", "csv"}), 0) << output();
  const std::string csv = output();
  // A header and the sweep's three jobs.
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4) << csv;
  EXPECT_NE(csv.find("300"), std::string::npos) << csv;
}

// It once exited 1, the code of a sweep whose jobs failed.
TEST_F(StoreOnReadOnlyDisk, ASweepThatCannotWriteItExitsWithTheStoreCode) {
  EXPECT_EQ(run({"sweep", (dir_ / "sweep.json").string(), "--db", db_}), 3) << output();
  EXPECT_NE(output().find("store.sqlite"), std::string::npos) << output();
}

}  // namespace
