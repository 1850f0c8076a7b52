// `granudamp export` and `granudamp import` as real processes on real SQLite files: a
// sweep's jobs, results and series arrive unchanged, imported jobs are reused by a later
// sweep like computed ones, importing twice adds nothing, and files from a newer engine,
// schema or format, or with an edited scene, are refused with nothing written.
#include <gtest/gtest.h>

#include "engine/packing.hpp"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "description_fixtures.hpp"
#include "engine/packing.hpp"
#include "granudamp_command.hpp"
#include "process.hpp"
#include "results/store.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;
using granudamp::results::JobRecord;
using granudamp::results::JobStatus;
using granudamp::results::Store;
using granudamp::testing::Finished;
using granudamp::testing::kQuick;
using granudamp::testing::Process;
using granudamp::testing::read_text;

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

class Transfer : public granudamp::testing::TempDirTest {
 protected:
  Transfer() : TempDirTest("granudamp_transfer_", "source.sqlite") {}

  // Runs `granudamp ARGS...` to its end (at most `timeout`).
  Finished granudamp(const std::vector<std::string>& args, std::chrono::seconds timeout = 120s) {
    return granudamp::testing::run_granudamp(args, dir_, timeout);
  }

  // Two tiny DEM jobs and two closed-form ones (no granules) in one sweep.
  fs::path write_sweep(const std::string& name) {
    json set = granudamp::testing::tiny_dem_set(0.01);
    const json description = {
        {"name", name},
        {"scene", kQuick.string()},
        {"set", set},
        {"axes",
         {{{"path", "granules.count"}, {"values", {0, 4}}},
          {{"path", "excitation.acceleration_m_s2"}, {"values", {1.0, 2.0}}}}}};
    const fs::path file = dir_ / (name + ".json");
    std::ofstream(file) << description.dump(2);
    return file;
  }

  // The source store with that sweep run to its end, exported to `file`.
  void run_and_export(const fs::path& file) {
    const Finished sweep = granudamp({"sweep", write_sweep("transfer").string(), "--db", db_});
    ASSERT_EQ(sweep.exit_code, 0) << sweep.err;
    const Finished exported = granudamp({"export", "--db", db_, "--out", file.string()});
    ASSERT_EQ(exported.exit_code, 0) << exported.err;
    EXPECT_NE(exported.err.find("exported 1 sweep(s), 4 job(s), 4 result(s)"), std::string::npos)
        << exported.err;
  }

  // Replaces the header line of a plain export by `header`.
  fs::path with_header(const fs::path& plain, const json& header) {
    std::vector<std::string> lines = lines_of(read_text(plain));
    lines[0] = header.dump();
    const fs::path edited = dir_ / "edited.jsonl";
    std::ofstream out(edited);
    for (const std::string& line : lines) out << line << "\n";
    return edited;
  }

  // Import of `file` into a fresh store must be refused naming `why`, creating no store.
  void expect_refused(const fs::path& file, const std::string& why) {
    const std::string target = (dir_ / "refused.sqlite").string();
    const Finished imported = granudamp({"import", "--db", target, file.string()});
    EXPECT_EQ(imported.exit_code, 2) << imported.err;
    EXPECT_NE(imported.err.find("import refused"), std::string::npos) << imported.err;
    EXPECT_NE(imported.err.find(why), std::string::npos) << imported.err;
    EXPECT_FALSE(fs::exists(target)) << "a refused file must not create a store";
  }
};

TEST_F(Transfer, RoundTripThroughGzipKeepsJobsResultsAndSeriesExactly) {
  const fs::path file = dir_ / "study.jsonl.gz";
  run_and_export(file);
  const std::string bytes = read_text(file);
  ASSERT_GE(bytes.size(), 2u);
  EXPECT_EQ(static_cast<unsigned char>(bytes[0]), 0x1f) << "gzip magic";
  EXPECT_EQ(static_cast<unsigned char>(bytes[1]), 0x8b) << "gzip magic";

  const std::string target = (dir_ / "target.sqlite").string();
  const Finished imported = granudamp({"import", "--db", target, file.string()});
  ASSERT_EQ(imported.exit_code, 0) << imported.err;
  EXPECT_NE(imported.out.find("4 result(s) stored, 0 already in the store, 0 left queued"),
            std::string::npos)
      << imported.out;

  Store source(db_), copy(target);
  const auto a = source.queue().jobs(1), b = copy.queue().jobs(1);
  ASSERT_EQ(a.size(), 4u);
  ASSERT_EQ(b.size(), a.size());
  EXPECT_EQ(copy.queue().sweep(1)->name, source.queue().sweep(1)->name);
  EXPECT_EQ(copy.queue().sweep(1)->description_json, source.queue().sweep(1)->description_json);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(b[i].identity, a[i].identity);
    EXPECT_EQ(b[i].scene_json, a[i].scene_json);
    EXPECT_EQ(b[i].settle_key, a[i].settle_key);
    EXPECT_EQ(b[i].status, JobStatus::succeeded);
    EXPECT_EQ(copy.queue().job_parameters(b[i].job_id), source.queue().job_parameters(a[i].job_id));
    const auto out_a = source.results().job_output(a[i].job_id),
               out_b = copy.results().job_output(b[i].job_id);
    ASSERT_TRUE(out_a && out_b);
    EXPECT_EQ(out_b->result_json, out_a->result_json);
    EXPECT_EQ(out_b->scalars, out_a->scalars);  // every double bit for bit
    EXPECT_EQ(out_b->series, out_a->series);
    EXPECT_EQ(out_b->wall_time_s, out_a->wall_time_s);
  }
  EXPECT_EQ(copy.results().results_table(1).rows, source.results().results_table(1).rows);
}

TEST_F(Transfer, AFailedJobIsExportedWithItsError) {
  // A poured bed asked for the lattice's count in a 5 cm bore of 3 mm lead: accepted at
  // submission (the check bounds a pour by the lattice), refused when the job pours it
  // (the pour holds fewer; PouredPacking's test), a few seconds in.
  granudamp::LinkSpec link;
  link.length_m = 0.05;
  const int lattice = granudamp::packing_capacity(link, 0.003, granudamp::PackingMethod::lattice, 1);
  const json description = {
      {"name", "refused"},
      {"scene", kQuick.string()},
      {"set",
       {{"link.length_m", 0.05}, {"granules.diameter_m", 0.003}, {"granules.packing", "poured"},
        {"granules.count", lattice}, {"numerics.duration_s", 0.05}}}};
  const fs::path sweep = dir_ / "refused.json";
  std::ofstream(sweep) << description.dump(2);
  const Finished run = granudamp({"sweep", sweep.string(), "--db", db_});
  EXPECT_EQ(run.exit_code, 1) << run.err;
  const fs::path file = dir_ / "refused.jsonl";
  ASSERT_EQ(granudamp({"export", "--db", db_, "--out", file.string()}).exit_code, 0);
  int failed = 0;
  for (const std::string& line : lines_of(read_text(file))) {
    const json record = json::parse(line);
    if (!record.contains("job")) continue;
    EXPECT_EQ(record["job"]["status"], "failed");
    EXPECT_NE(record["job"].value("error", "").find("/granules/count"), std::string::npos) << line;
    ++failed;
  }
  EXPECT_EQ(failed, 1);
  // Imported, the job is queued again (its error is for the reader, not a result).
  const Finished imported =
      granudamp({"import", "--db", (dir_ / "target.sqlite").string(), file.string()});
  EXPECT_EQ(imported.exit_code, 0) << imported.err;
  EXPECT_NE(imported.out.find("1 left queued"), std::string::npos) << imported.out;
}

TEST_F(Transfer, ImportedJobsAreReusedByALaterSweepAndASecondImportAddsNothing) {
  const fs::path file = dir_ / "study.jsonl";
  run_and_export(file);
  EXPECT_EQ(read_text(file).front(), '{') << "a name without .gz is plain JSON lines";
  const std::string target = (dir_ / "target.sqlite").string();
  ASSERT_EQ(granudamp({"import", "--db", target, file.string()}).exit_code, 0);
  const Finished again = granudamp({"import", "--db", target, file.string()});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("0 result(s) stored, 4 already in the store"), std::string::npos)
      << again.out;
  {
    Store copy(target);
    EXPECT_EQ(copy.queue().sweeps_after(0, 10).size(), 1u) << "the second import resumed the sweep";
  }
  // The same jobs under another sweep name: every one is reused, none runs.
  const Finished sweep = granudamp({"sweep", write_sweep("again").string(), "--db", target});
  ASSERT_EQ(sweep.exit_code, 0) << sweep.err;
  EXPECT_NE(sweep.err.find("4 jobs, 4 already succeeded"), std::string::npos) << sweep.err;
  Store copy(target);
  for (const JobRecord& job : copy.queue().jobs(2)) {
    EXPECT_TRUE(job.reused);
    EXPECT_EQ(job.attempts, 0) << "an imported result is not computed again";
  }
}

TEST_F(Transfer, FilesFromANewerEngineSchemaOrFormatAreRefused) {
  const fs::path file = dir_ / "study.jsonl";
  run_and_export(file);
  const json header = json::parse(lines_of(read_text(file))[0]);
  EXPECT_EQ(header["format"], "granudamp-export");

  json newer_engine = header;
  newer_engine["engine_version"] = "granudamp-engine 99.0.0";
  expect_refused(with_header(file, newer_engine),
                 "written by granudamp-engine 99.0.0, newer than this build's");

  json newer_schema = header;
  newer_schema["schema_version"] = Store::schema_version() + 1;
  expect_refused(with_header(file, newer_schema),
                 "newer than this build's " + std::to_string(Store::schema_version()));

  json newer_format = header;
  newer_format["format_version"] = 2;
  expect_refused(with_header(file, newer_format), "export format version 2, newer");

  expect_refused(with_header(file, {{"format", "something else"}}), "not a granudamp export");
}

TEST_F(Transfer, AnEditedSceneOrAMalformedLineIsRefusedWithNothingWritten) {
  const fs::path file = dir_ / "study.jsonl";
  run_and_export(file);
  std::vector<std::string> lines = lines_of(read_text(file));
  // A job whose scene was changed after it ran: its result would be reused for a scene it
  // does not belong to.
  for (std::string& line : lines) {
    json record = json::parse(line);
    if (!record.contains("job") || record["job"]["parameters"].empty()) continue;
    std::string& scene = record["job"]["scene_json"].get_ref<std::string&>();
    const std::size_t at = scene.find("\"restitution\":0.04");
    ASSERT_NE(at, std::string::npos) << scene;
    scene.replace(at, 18, "\"restitution\":0.05");
    line = record.dump();
    break;
  }
  const fs::path edited = dir_ / "edited-scene.jsonl";
  {
    std::ofstream out(edited);
    for (const std::string& line : lines) out << line << "\n";
  }
  expect_refused(edited, "its identity is not the hash of its scene");

  lines = lines_of(read_text(file));
  lines[2] = "{\"job\": {\"sweep\": 1";
  const fs::path broken = dir_ / "broken.jsonl";
  {
    std::ofstream out(broken);
    for (const std::string& line : lines) out << line << "\n";
  }
  expect_refused(broken,
                 "broken.jsonl:3: malformed\n(top level): malformed JSON in the record at line 1");

  // A field of the wrong type: refused by its pointer in the line's record, the cause on a
  // line of its own, not as the JSON library's message.
  lines = lines_of(read_text(file));
  json job = json::parse(lines[2]);
  ASSERT_TRUE(job.contains("job")) << lines[2];
  job["job"]["index"] = "first";
  lines[2] = job.dump();
  const fs::path mistyped = dir_ / "mistyped.jsonl";
  {
    std::ofstream out(mistyped);
    for (const std::string& line : lines) out << line << "\n";
  }
  expect_refused(mistyped,
                 "mistyped.jsonl:3: malformed\n/job/index: is \"first\", which is not an integer");
}

}  // namespace
