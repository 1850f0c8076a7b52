// The Slurm spool's files read back (sweeper/scheduling/slurm_spool.hpp) when they are not
// what a worker wrote: the error names the file and keeps the JSON reader's own error (its
// position) as a field of its own, the cause, with the kind of the owner's fault (failed:
// the spool is the service's, not the client's input). No cluster is needed: these are the
// files alone.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "engine/error.hpp"
#include "sweeper/scheduling/slurm_spool.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using granudamp::Error;
using granudamp::ErrorKind;
namespace slurm = granudamp::sweeper::slurm;

class SpoolFiles : public granudamp::testing::TempDirTest {
 protected:
  SpoolFiles() : TempDirTest("granudamp_spool_files_", "unused.sqlite") {}
  // The Error `read` throws; a failed test when it throws none.
  template <class Read>
  static Error refusal(Read read) {
    try {
      read();
    } catch (const Error& e) {
      return e;
    }
    ADD_FAILURE() << "the file was read";
    return Error("", "none");
  }
};

TEST_F(SpoolFiles, ATruncatedResultFileIsAFailureWithTheReadersPositionAsItsCause) {
  const fs::path result = file("job-7.result.json", "{\"job_id\": 7, \"result_json\": ");
  const Error e = refusal([&] { slurm::read_outcome(result); });
  EXPECT_EQ(e.kind(), ErrorKind::failed);
  ASSERT_EQ(e.fields().size(), 2u) << e.what();
  EXPECT_EQ(e.fields()[0].message, result.string() + " is a damaged result file");
  EXPECT_NE(e.fields()[1].message.find("malformed JSON in result file " + result.string() +
                                       " at line 1, column"),
            std::string::npos)
      << e.what();
}

TEST_F(SpoolFiles, AResultFieldOfTheWrongTypeIsAFailureNamingTheFile) {
  const fs::path result = file("job-8.result.json", R"({"job_id": 8, "error": 42})");
  const Error e = refusal([&] { slurm::read_outcome(result); });
  EXPECT_EQ(e.kind(), ErrorKind::failed);
  EXPECT_NE(e.message().find(result.string() + " is a damaged result file"), std::string::npos)
      << e.what();
  EXPECT_EQ(std::string(e.what()).find("json.exception"), std::string::npos)
      << "no library message: " << e.what();
}

TEST_F(SpoolFiles, ATaskFileThatIsNotJsonIsAFailureWithTheReadersPositionAsItsCause) {
  const fs::path task = file("job-9.task.json", "{\"kind\": \"run\",\n \"job_id\": }\n");
  const Error e = refusal([&] { slurm::read_task_file(task); });
  EXPECT_EQ(e.kind(), ErrorKind::failed);
  ASSERT_EQ(e.fields().size(), 2u) << e.what();
  EXPECT_EQ(e.fields()[0].message, task.string() + " is not a task file");
  EXPECT_EQ(e.fields()[1].pointer, "");
  EXPECT_NE(e.fields()[1].message.find("at line 2, column"), std::string::npos) << e.what();
}

}  // namespace
