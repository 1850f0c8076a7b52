// The results store on a disk that cannot be written: `granudamp results` still reads it,
// and a command that must write says so with its own exit code (3), not the failed-jobs
// code (1). The disk is a real tmpfs, remounted read-only; the test needs root (CI runs
// as root) and is skipped, saying why, where mounting is not allowed.
#include <gtest/gtest.h>
#include <linux/capability.h>
#include <sys/mount.h>
#include <sys/prctl.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "description_fixtures.hpp"
#include "serve_process.hpp"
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

// A store file the server may read but not write (what a chmod a-w store is to a user):
// POSTs once answered 500. It is the disk's fault, and passes: 503 with the reason and
// Retry-After, while reads go on. Root writes any file whatever its mode, so the server is
// started without CAP_DAC_OVERRIDE (dropped from this test process's bounding set: each
// ctest test is a process of its own); skipped, saying why, where that is not allowed.
class StoreFileReadOnly : public granudamp::testing::TempDirTest {
 protected:
  StoreFileReadOnly() : TempDirTest("granudamp_rofile_", "store.sqlite") {}
};

TEST_F(StoreFileReadOnly, TheServerAnswersWrites503AndReadsAsBefore) {
  const nlohmann::json sweep = granudamp::testing::zero_granule_sweep("ro", {100, 200, 300});
  std::ofstream(dir_ / "sweep.json") << sweep.dump();
  const granudamp::testing::Finished made = granudamp::testing::run_granudamp(
      {"sweep", (dir_ / "sweep.json").string(), "--db", db_}, dir_, std::chrono::seconds(120));
  ASSERT_EQ(made.exit_code, 0) << made.out << made.err;
  fs::permissions(db_, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  if (::prctl(PR_CAPBSET_DROP, CAP_DAC_OVERRIDE, 0, 0, 0) != 0) {
    GTEST_SKIP() << "cannot drop CAP_DAC_OVERRIDE here: " << std::strerror(errno);
  }
  granudamp::testing::Server server(dir_, db_);
  ASSERT_GT(server.port(), 0) << server.errors();
  auto client = server.client();
  const nlohmann::json another = granudamp::testing::zero_granule_sweep("ro-new", {400});
  const httplib::Result posted = client->Post("/v1/sweeps", another.dump(), "application/json");
  ASSERT_TRUE(posted);
  EXPECT_EQ(posted->status, 503) << posted->body;
  EXPECT_EQ(posted->get_header_value("Retry-After"), "60");
  EXPECT_EQ(nlohmann::json::parse(posted->body)["type"], "urn:granudamp:problem:store-read-only")
      << posted->body;
  const httplib::Result listed = client->Get("/v1/sweeps");
  ASSERT_TRUE(listed);
  EXPECT_EQ(listed->status, 200);
  EXPECT_EQ(nlohmann::json::parse(listed->body)["sweeps"].size(), 1u) << listed->body;
  server.process().signal(SIGTERM);
  EXPECT_EQ(server.process().wait(std::chrono::seconds(20)), 0) << server.errors();
}

}  // namespace
