// The granudamp command line, run as a real process (GRANUDAMP_BINARY): exit codes, what
// goes to stdout and stderr, and the files --out writes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "description_fixtures.hpp"
#include "engine/scene.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kExamples = fs::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes";

struct Finished {
  int exit_code = -1;
  std::string out, err;
};

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Runs `granudamp ARGS` (ARGS as shell words), stdout and stderr captured.
Finished granudamp(const std::string& args) {
  const fs::path dir =
      fs::temp_directory_path() / ("granudamp_cli_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::string command = std::string("'") + GRANUDAMP_BINARY + "' " + args + " >'" +
                              (dir / "out").string() + "' 2>'" + (dir / "err").string() + "'";
  const int status = std::system(command.c_str());
  Finished f;
  f.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  f.out = read_text(dir / "out");
  f.err = read_text(dir / "err");
  fs::remove_all(dir);
  return f;
}

// The example scene `name`, quoted for the shell.
std::string scene(const char* name) {
  std::string quoted = "'";
  quoted += (kExamples / name).string();
  quoted += '\'';
  return quoted;
}

TEST(Cli, VersionPrintsTheEngineVersion) {
  const Finished f = granudamp("--version");
  EXPECT_EQ(f.exit_code, 0);
  EXPECT_EQ(f.out, std::string(granudamp::kEngineVersion) + "\n");
}

TEST(Cli, OutOfRangeSetExitsWithTwoAndNamesTheRange) {
  const Finished f = granudamp("run " + scene("quick.json") + " --set granules.mass_kg=-1");
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.err.find("/granules/mass_kg"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("accepted: number >= 0, kg"), std::string::npos) << f.err;
  EXPECT_EQ(f.out, "") << "nothing ran, so no result";
}

TEST(Cli, UnknownSetPathExitsWithTwo) {
  const Finished f = granudamp("run --set granules.mas_kg=1 " + scene("quick.json"));
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.err.find("/granules/mas_kg"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("mass_kg"), std::string::npos) << f.err;
}

TEST(Cli, WrongTypeSetExitsWithTwo) {
  const Finished f = granudamp("run " + scene("quick.json") + " --set effects.gravity=maybe");
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.err.find("/effects/gravity"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("true or false"), std::string::npos) << f.err;
}

TEST(Cli, MissingOrMalformedSceneExitsWithTwo) {
  EXPECT_EQ(granudamp("run /nonexistent/scene.json").exit_code, 2);
  const fs::path bad = fs::temp_directory_path() / "granudamp_cli_test_bad.json";
  std::ofstream(bad) << "{\"kind\": \"damper\",\n \"link\": }\n";
  const Finished f = granudamp("run '" + bad.string() + "'");
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.err.find("line 2, column"), std::string::npos) << f.err;
  fs::remove(bad);
}

// The exit code comes from the error's kind: a scene that is a JSON array is the input's
// fault although its error names no field (the pointer once decided: exit 1, "failed").
TEST(Cli, AnInputErrorWithoutAPointerStillExitsWithTwo) {
  const fs::path bad = fs::temp_directory_path() / "granudamp_cli_test_array.json";
  std::ofstream(bad) << "[1, 2]\n";
  const Finished f = granudamp("run '" + bad.string() + "'");
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("array"), std::string::npos) << f.err;
  fs::remove(bad);
}

TEST(Cli, UsageErrorsExitWithTwo) {
  EXPECT_EQ(granudamp("").exit_code, 2) << "a subcommand is required";
  EXPECT_EQ(granudamp("run").exit_code, 2) << "a scene is required";
  EXPECT_EQ(granudamp("run " + scene("quick.json") + " --threads 0").exit_code, 2);
  EXPECT_EQ(granudamp("frobnicate").exit_code, 2);
}

// Runs the engine: passes once the DEM core is built.
TEST(Cli, RunPrintsTheResultAndWritesOut) {
  const fs::path out = fs::temp_directory_path() / "granudamp_cli_test_run";
  fs::remove_all(out);
  const Finished f = granudamp("run " + scene("particles-hertz-sphere-sphere.json") + " --out '" +
                               out.string() + "' --threads 1");
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const json result = json::parse(f.out);
  ASSERT_EQ(result["particles"].size(), 2u);
  EXPECT_EQ(json::parse(read_text(out / "result.json")), result);
  EXPECT_TRUE(fs::exists(out / "scene.json"));
  EXPECT_FALSE(fs::exists(out / "series.csv")) << "a particle scene has no link series";
  fs::remove_all(out);
}

// An inner error reaches the user as a cause: a first line saying what of the command was
// refused, then the inner error's own fields, each with its pointer, on lines of their own
// (never folded into one message), and the exit code of the input's fault.
class CliCause : public granudamp::testing::TempDirTest {
 protected:
  CliCause() : TempDirTest("granudamp_cli_cause_", "unused.sqlite") {}
  // `predict` of the quick damper from the map `text`.
  Finished predict(const std::string& text) {
    return granudamp("predict " + scene("quick.json") + " --map '" +
                     file("map.json", text).string() + "'");
  }
  static std::string map_with(const std::string& grid_and_points) {
    return R"({"format": "granudamp-apparent-mass-map", "format_version": 1, )" + grid_and_points +
           "}";
  }
};

TEST_F(CliCause, AMapThatIsNotJsonIsRefusedWithTheReadersPositionAsTheCause) {
  const Finished f = predict("{\"format\": ");
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("map.json is refused\n(top level): malformed JSON in"), std::string::npos)
      << f.err;
  EXPECT_NE(f.err.find("at line 1, column"), std::string::npos) << f.err;
  EXPECT_EQ(f.out, "");
}

TEST_F(CliCause, AMapValueOfTheWrongTypeIsRefusedByItsPointer) {
  const Finished f = predict(map_with(
      R"("frequencies_Hz": [230], "accelerations_m_s2": [1], "points": [{"frequency_Hz": 230,
      "acceleration_m_s2": 1, "in_phase_kg": "heavy", "dissipative_kg": 0, "uncertainty_kg": null}])"));
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("/points/0/in_phase_kg: --map"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("is a JSON string (accepted: a number)"), std::string::npos) << f.err;
  EXPECT_EQ(f.err.find("json.exception"), std::string::npos) << "no library message: " << f.err;
}

TEST_F(CliCause, AMapWhosePointsDoNotFillItsGridIsRefusedWithTheMapsOwnFieldAsTheCause) {
  const Finished f = predict(map_with(
      R"("frequencies_Hz": [220, 240], "accelerations_m_s2": [1], "points": [{"frequency_Hz": 220,
      "acceleration_m_s2": 1, "in_phase_kg": 0.5, "dissipative_kg": 0, "uncertainty_kg": 0}])"));
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("map.json is refused\n/points: holds 1 points for a grid of 2"),
            std::string::npos)
      << f.err;
}

TEST_F(CliCause, AVtkDirectoryThatCannotBeMadeIsRefusedBeforeTheRunWithTheWritersReason) {
  const fs::path blocker = file("a-file", "not a directory\n");
  const Finished f =
      granudamp("run " + scene("quick.json") + " --vtk '" + (blocker / "vtk").string() + "'");
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("vtk is refused\n(top level): cannot create the VTK directory"),
            std::string::npos)
      << f.err;
  EXPECT_EQ(f.out, "") << "nothing ran";
}

// A missing installed schema is the installation's fault: exit 1 (failed), not 2, from
// `run` and from `predict` alike, the reader's error as the cause.
TEST_F(CliCause, AMissingSchemaIsAFailureNotTheScenesFault) {
  ASSERT_EQ(setenv("GRANUDAMP_SCHEMA_DIR", "/nonexistent/schemas", 1), 0);
  const Finished run = granudamp("run " + scene("quick.json"));
  const Finished predicted = predict("{}");
  unsetenv("GRANUDAMP_SCHEMA_DIR");
  for (const Finished& f : {run, predicted}) {
    EXPECT_EQ(f.exit_code, 1) << f.err;
    EXPECT_NE(f.err.find("is unusable (set GRANUDAMP_SCHEMA_DIR to the directory of "
                         "scene.schema.json)\n(top level): cannot read scene schema"),
              std::string::npos)
        << f.err;
  }
}

// An installed schema the validator cannot use (a misspelt keyword) is the installation's
// fault, exit 1; where in the schema travels as the cause's pointer, on its own line.
TEST_F(CliCause, AnInstalledSchemaWithAnUnknownKeywordIsAFailureNamingWhereInIt) {
  const fs::path schemas = dir_ / "schemas";
  fs::create_directories(schemas);
  for (const auto& entry : fs::directory_iterator(fs::path(GRANUDAMP_SOURCE_DIR) / "schemas")) {
    fs::copy_file(entry.path(), schemas / entry.path().filename());
  }
  json scene_schema = json::parse(read_text(schemas / "scene.schema.json"));
  scene_schema["definitions"]["granules"]["properties"]["count"]["maximun"] = 3;
  std::ofstream(schemas / "scene.schema.json", std::ios::trunc) << scene_schema.dump(2);
  ASSERT_EQ(setenv("GRANUDAMP_SCHEMA_DIR", schemas.c_str(), 1), 0);
  const Finished f = granudamp("run " + scene("quick.json"));
  unsetenv("GRANUDAMP_SCHEMA_DIR");
  EXPECT_EQ(f.exit_code, 1) << f.err;
  EXPECT_NE(f.err.find("scene schema " + (schemas / "scene.schema.json").string() +
                       " is unusable (set GRANUDAMP_SCHEMA_DIR to the directory of "
                       "scene.schema.json)\n/definitions/granules/properties/count: unknown "
                       "keyword \"maximun\""),
            std::string::npos)
      << f.err;
  EXPECT_EQ(f.out, "") << "nothing ran";
}

// An export file that cannot be written is a failure (exit 1), not the input's fault; a
// file to import that zlib cannot read is refused (exit 2). Each says what did not happen,
// the file, then the system's or zlib's reason on a line of its own.
TEST_F(CliCause, ExportAndImportFilesThatCannotBeWrittenOrReadSayTheFileThenTheReason) {
  const fs::path sweep =
      file("sweep.json", granudamp::testing::zero_granule_sweep("s", {100}).dump());
  const std::string db = (dir_ / "store.sqlite").string();
  const Finished swept = granudamp("sweep '" + sweep.string() + "' --db '" + db + "'");
  ASSERT_EQ(swept.exit_code, 0) << swept.err;

  const std::string out = (dir_ / "missing" / "export.jsonl.gz").string();
  const Finished exported = granudamp("export --db '" + db + "' --out '" + out + "'");
  EXPECT_EQ(exported.exit_code, 1) << exported.err;
  EXPECT_NE(exported.err.find("the export to " + out + " failed\n(top level): " + out +
                              " cannot be opened for writing\n(top level): No such file or "
                              "directory"),
            std::string::npos)
      << exported.err;
  const Finished no_sweep = granudamp("export --db '" + db + "' --sweep 7");
  EXPECT_EQ(no_sweep.exit_code, 2) << no_sweep.err;
  EXPECT_NE(no_sweep.err.find("the export to standard output is refused\n(top level): --sweep "
                              "7: no such sweep in the store"),
            std::string::npos)
      << no_sweep.err;

  // A gzip header, then a deflate block of the reserved type 3.
  const fs::path damaged = dir_ / "damaged.jsonl.gz";
  std::ofstream(damaged, std::ios::binary)
      << std::string("\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03\x07\x00\x00\x00", 14);
  const std::string target = (dir_ / "imported.sqlite").string();
  const Finished imported = granudamp("import --db '" + target + "' '" + damaged.string() + "'");
  EXPECT_EQ(imported.exit_code, 2) << imported.err;
  EXPECT_NE(imported.err.find("import refused: " + damaged.string() +
                              " cannot be read\n(top level): invalid block type"),
            std::string::npos)
      << imported.err;
  EXPECT_FALSE(fs::exists(target)) << "a refused file makes no store";
}

TEST_F(CliCause, AWorkersTaskFileThatIsNotJsonIsRefusedWithTheReadersPositionAsTheCause) {
  const fs::path task = file("task.json", "{\"kind\": \"run\",\n \"job_id\": }\n");
  const Finished f = granudamp("worker '" + task.string() + "'");
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("task.json is not a task file\n(top level): malformed JSON in task file"),
            std::string::npos)
      << f.err;
  EXPECT_NE(f.err.find("at line 2, column"), std::string::npos) << f.err;
}

}  // namespace
