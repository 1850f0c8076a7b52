#pragma once
// A TempDirTest whose store lives on a small tmpfs of its own, mounted at dir_/disk (root
// only; skipped, saying why, where it cannot be mounted): a disk that can be filled or made
// read-only without touching the machine's. db_ is disk_/store.sqlite. run() runs the
// granudamp command, its output off that disk (in dir_).
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "granudamp_command.hpp"
#include "temp_dir_fixture.hpp"

namespace granudamp::testing {

class TmpfsTest : public TempDirTest {
 protected:
  // `options`: the tmpfs mount options, e.g. "size=8m".
  TmpfsTest(std::string prefix, std::string options)
      : TempDirTest(std::move(prefix), "unused.sqlite"), options_(std::move(options)) {}
  void SetUp() override {
    TempDirTest::SetUp();
    disk_ = dir_ / "disk";
    std::filesystem::create_directories(disk_);
    if (::mount("tmpfs", disk_.c_str(), "tmpfs", 0, options_.c_str()) != 0) {
      GTEST_SKIP() << "cannot mount a tmpfs here (needs root): " << std::strerror(errno);
    }
    mounted_ = true;
    db_ = (disk_ / "store.sqlite").string();
  }
  void TearDown() override {
    if (mounted_) ::umount2(disk_.c_str(), MNT_DETACH);
    TempDirTest::TearDown();
  }

  // `granudamp ARGS...` to its end (at most 120 s); its exit code.
  int run(const std::vector<std::string>& args) {
    last_ = run_granudamp(args, dir_, std::chrono::seconds(120));
    return last_.exit_code;
  }
  // stdout then stderr of the last run().
  std::string output() const { return last_.out + last_.err; }

  std::filesystem::path disk_;
  std::string options_;
  Finished last_;  // the last run()

 private:
  bool mounted_ = false;
};

}  // namespace granudamp::testing
