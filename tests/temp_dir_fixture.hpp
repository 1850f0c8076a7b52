#pragma once
// A fresh directory per test, named after the process and the test, removed afterwards;
// db_ is the path of a database file inside it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace granudamp::testing {

class TempDirTest : public ::testing::Test {
 protected:
  TempDirTest(std::string prefix, std::string db_file)
      : prefix_(std::move(prefix)), db_file_(std::move(db_file)) {}
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           (prefix_ + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / db_file_).string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // `text` as the file `name` in the test's directory.
  std::filesystem::path file(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }

  std::filesystem::path dir_;
  std::string db_;

 private:
  std::string prefix_, db_file_;
};

}  // namespace granudamp::testing
