#pragma once
// A TempDirTest whose store lives on a small tmpfs of its own, mounted at dir_/disk (root
// only; skipped, saying why, where it cannot be mounted): a disk that can be filled or made
// read-only without touching the machine's. db_ is disk_/store.sqlite.
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>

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

  std::filesystem::path disk_;
  std::string options_;

 private:
  bool mounted_ = false;
};

}  // namespace granudamp::testing
