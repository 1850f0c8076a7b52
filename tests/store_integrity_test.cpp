// A damaged store is reported, never served (docs/reliability.md "Faults"): a file whose
// structure SQLite finds broken is refused when it is opened (PRAGMA quick_check), and a
// stored result whose bytes changed on disk, which SQLite cannot see, fails its checksum
// (schema version 7) when it is read. The damage is done to the real file, byte by byte.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "description_fixtures.hpp"
#include "process.hpp"
#include "results/store.hpp"
#include "serve_process.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using granudamp::testing::answer_of;
using granudamp::testing::Process;
using namespace std::chrono_literals;

std::string file_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& file, const std::string& bytes) {
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
}

// The first column of the first row of `sql` on `file`, read with SQLite alone.
std::string sql_value(const std::string& file, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* statement = nullptr;
  std::string value = "(no row)";
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &statement, nullptr) == SQLITE_OK &&
      sqlite3_step(statement) == SQLITE_ROW) {
    const auto* text = sqlite3_column_text(statement, 0);
    value = text ? reinterpret_cast<const char*>(text) : "(null)";
  } else {
    value = std::string("(error: ") + sqlite3_errmsg(db) + ")";
  }
  sqlite3_finalize(statement);
  sqlite3_close(db);
  return value;
}

class DamagedStore : public granudamp::testing::TempDirTest {
 protected:
  DamagedStore() : TempDirTest("granudamp_damaged_", "store.sqlite") {}
  void SetUp() override {
    TempDirTest::SetUp();
    // Three jobs of the bare link (no granules: closed form, no DEM), as a user would.
    const nlohmann::json sweep = granudamp::testing::zero_granule_sweep("damaged", {100, 200, 300});
    std::ofstream(dir_ / "sweep.json") << sweep.dump();
    ASSERT_EQ(run({"sweep", (dir_ / "sweep.json").string(), "--db", db_}), 0) << output();
    // The process closed the store: the WAL is checkpointed into the file and removed.
    ASSERT_FALSE(fs::exists(db_ + "-wal"));
  }
  int run(const std::vector<std::string>& args) {
    Process p(args, dir_ / "out.txt", dir_ / "err.txt");
    return p.wait(120s);
  }
  std::string output() const { return file_bytes(dir_ / "out.txt") + file_bytes(dir_ / "err.txt"); }
};

// SQLite keeps no checksum of its pages: a changed digit in a result is a valid file and
// a valid JSON document, and only the result's own checksum tells.
TEST_F(DamagedStore, AChangedDigitInAStoredResultIsReportedNotServed) {
  const std::string result = sql_value(db_, "SELECT result_json FROM results WHERE job_id = 2");
  // A key no other row or table definition holds, with the start of its value.
  const std::string key = "\"bare_transmissibility_dB\"";
  const std::size_t at = result.find(key);
  ASSERT_NE(at, std::string::npos) << result;
  const std::string stored_text = result.substr(at, key.size() + 8);
  std::string bytes = file_bytes(db_);
  const std::size_t in_file = bytes.find(stored_text);
  ASSERT_NE(in_file, std::string::npos) << "the result is stored as text in the file";
  ASSERT_EQ(bytes.find(stored_text, in_file + 1), std::string::npos) << "and only once";
  const std::size_t digit = bytes.find_first_of("0123456789", in_file + key.size());
  ASSERT_LT(digit, in_file + stored_text.size());
  bytes[digit] = bytes[digit] == '9' ? '1' : static_cast<char>(bytes[digit] + 1);
  write_bytes(db_, bytes);
  ASSERT_EQ(sql_value(db_, "PRAGMA quick_check"), "ok") << "SQLite sees nothing wrong";

  try {
    granudamp::results::Store store(db_);
    store.results().result_json(2);
    ADD_FAILURE() << "the changed result was served";
  } catch (const granudamp::results::StoreError& e) {
    EXPECT_EQ(e.fault(), granudamp::results::StoreFault::damaged);
    EXPECT_NE(std::string(e.what()).find("job 2's stored result does not match its checksum"),
              std::string::npos)
        << e.what();
  }
  {  // the other jobs' results are still served
    granudamp::results::Store store(db_);
    EXPECT_TRUE(store.results().result_json(1).has_value());
    EXPECT_TRUE(store.results().result_json(3).has_value());
  }

  // Over HTTP: a 500 that says the store is damaged; the server keeps serving the rest.
  granudamp::testing::Server server(dir_, db_);
  ASSERT_GT(server.port(), 0) << server.errors();
  const auto http = server.client();
  const auto damaged = answer_of(http->Get("/v1/jobs/2"));
  EXPECT_EQ(damaged.status, 500) << damaged.body;
  EXPECT_NE(damaged.body.find("urn:granudamp:problem:store-damaged"), std::string::npos)
      << damaged.body;
  EXPECT_EQ(damaged.body.find("transmissibility_dB"), std::string::npos) << "nothing served";
  EXPECT_EQ(answer_of(http->Get("/v1/jobs/1")).status, 200);
  EXPECT_NE(server.errors().find("checksum"), std::string::npos) << server.errors();
  server.process().signal(SIGTERM);
  EXPECT_EQ(server.process().wait(20s), 0);
}

// A b-tree page overwritten (as a failing disk or a stray write would): every command
// refuses the file when it opens it, saying it is damaged, and changes no byte of it.
TEST_F(DamagedStore, ABrokenPageIsFoundWhenTheStoreIsOpened) {
  std::string bytes = file_bytes(db_);
  const std::size_t page_size = std::stoul(sql_value(db_, "PRAGMA page_size"));
  ASSERT_GE(bytes.size(), 3 * page_size);
  // Page 2: the first table created (sweeps). Its header's first byte is the page type.
  std::fill_n(bytes.begin() + static_cast<std::ptrdiff_t>(page_size), 8, '\xff');
  write_bytes(db_, bytes);
  for (const std::vector<std::string>& command :
       {std::vector<std::string>{"results", "--db", db_},
        std::vector<std::string>{"sweep", (dir_ / "sweep.json").string(), "--db", db_}}) {
    EXPECT_EQ(run(command), 3) << command[0] << ": " << output();
    EXPECT_NE(output().find("the database file is damaged (PRAGMA quick_check:"), std::string::npos)
        << output();
    EXPECT_EQ(file_bytes(db_), bytes) << command[0] << " changed the damaged file";
  }
}

}  // namespace
