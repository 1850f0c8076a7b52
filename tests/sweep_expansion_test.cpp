// Sweep descriptions and their expansion into jobs (sweeper/sweeps/sweep.hpp, docs/sweeps.md):
// the order, the values ranges lay out, repeats, the limit, refusals with their pointer,
// and job identities.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/error.hpp"
#include "engine/io/scene_json.hpp"
#include "results/digest.hpp"
#include "sweeper/sweeps/sweep.hpp"

namespace granudamp::sweeper {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const fs::path kScenes = fs::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes";

// A sweep over the quick scene with the given fields added.
json quick_sweep(json fields) {
  json sweep = {{"name", "test"}, {"scene", (kScenes / "quick.json").string()}};
  if (fields.is_object()) sweep.update(fields);
  return sweep;
}

Sweep parse(const json& description) {
  return parse_sweep(description.dump(), fs::current_path(), "test sweep");
}

// The value at dotted `path` in each job's canonical scene, in job order.
std::vector<double> column(const std::vector<Job>& jobs, const std::string& path) {
  std::vector<double> values;
  const json::json_pointer pointer(
      io::parse_override(path + "=0").pointer);  // the loader's own path reading
  for (const Job& job : jobs) values.push_back(json::parse(job.record.scene_json).at(pointer));
  return values;
}

// The pointer of the refusal parse() gives, and its message in `message`.
std::string refusal(const json& description, std::string* message = nullptr) {
  try {
    parse(description);
  } catch (const Error& e) {
    if (message) *message = e.what();
    return e.pointer();
  }
  return "(accepted)";
}

TEST(SweepExpansion, GridVariesTheLastAxisFastest) {
  const std::vector<Job> jobs = expand(parse(
      quick_sweep({{"axes",
                    {{{"path", "granules.mass_kg"}, {"values", {0.5, 1.0}}},
                     {{"path", "excitation.acceleration_m_s2"}, {"values", {0.5, 1.0, 2.0}}}}}})));
  ASSERT_EQ(jobs.size(), 6u);
  EXPECT_EQ(column(jobs, "granules.mass_kg"), (std::vector<double>{0.5, 0.5, 0.5, 1, 1, 1}));
  EXPECT_EQ(column(jobs, "excitation.acceleration_m_s2"),
            (std::vector<double>{0.5, 1, 2, 0.5, 1, 2}));
  // An axis on mass replaces the scene's fill_ratio (its alternative), as --set does.
  EXPECT_FALSE(json::parse(jobs[0].record.scene_json)["granules"].contains("fill_ratio"));
}

TEST(SweepExpansion, ZipReadsAxesSideBySide) {
  const std::vector<Job> jobs = expand(parse(
      quick_sweep({{"combine", "zip"},
                   {"axes",
                    {{{"path", "excitation.frequency_Hz"}, {"values", {80, 230, 315}}},
                     {{"path", "excitation.acceleration_m_s2"}, {"values", {0.5, 1.0, 2.0}}}}}})));
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(column(jobs, "excitation.frequency_Hz"), (std::vector<double>{80, 230, 315}));
  EXPECT_EQ(column(jobs, "excitation.acceleration_m_s2"), (std::vector<double>{0.5, 1, 2}));
}

TEST(SweepExpansion, ZipOfUnequalLengthsIsRefusedAtTheShorterAxis) {
  std::string message;
  EXPECT_EQ(
      refusal(quick_sweep(
                  {{"combine", "zip"},
                   {"axes",
                    {{{"path", "excitation.frequency_Hz"}, {"values", {80, 230}}},
                     {{"path", "excitation.acceleration_m_s2"}, {"values", {0.5, 1.0, 2.0}}}}}}),
              &message),
      "/axes/1");
  EXPECT_NE(message.find("equal length"), std::string::npos) << message;
}

TEST(SweepExpansion, LinearRangeWithNumIncludesBothEnds) {
  const Sweep sweep = parse(quick_sweep(
      {{"axes",
        {{{"path", "excitation.acceleration_m_s2"}, {"start", 0.5}, {"stop", 2.0}, {"num", 4}}}}}));
  // 0.5 + k * 0.5: exact in binary, so compared exactly.
  EXPECT_EQ(sweep.axes.at(0).values, (std::vector<double>{0.5, 1.0, 1.5, 2.0}));
}

TEST(SweepExpansion, LogRangeWithNumHasEqualRatios) {
  const Sweep sweep = parse(quick_sweep({{"axes",
                                          {{{"path", "excitation.frequency_Hz"},
                                            {"start", 10},
                                            {"stop", 1000},
                                            {"num", 3},
                                            {"scale", "log"}}}}}));
  // Range points are rounded to 12 significant digits (docs/sweeps.md), so 10^1.5 * 10 is
  // exactly 100.
  EXPECT_EQ(sweep.axes.at(0).values, (std::vector<double>{10, 100, 1000}));
}

TEST(SweepExpansion, LinearRangeWithStepStopsAtStop) {
  const Sweep up = parse(quick_sweep(
      {{"axes", {{{"path", "granules.mass_kg"}, {"start", 0.1}, {"stop", 0.5}, {"step", 0.1}}}}}));
  // 0.1 + 2 * 0.1 is 0.30000000000000004 in binary; tidied to the 0.3 a list would name.
  EXPECT_EQ(up.axes.at(0).values, (std::vector<double>{0.1, 0.2, 0.3, 0.4, 0.5}));
  const Sweep partial = parse(quick_sweep(
      {{"axes", {{{"path", "granules.mass_kg"}, {"start", 1.0}, {"stop", 0.0}, {"step", 0.4}}}}}));
  EXPECT_EQ(partial.axes.at(0).values, (std::vector<double>{1.0, 0.6, 0.2}))
      << "a step runs towards stop and stops before passing it";
}

TEST(SweepExpansion, LogRangeWithStepMultipliesByTheStep) {
  const Sweep sweep = parse(quick_sweep({{"axes",
                                          {{{"path", "excitation.acceleration_m_s2"},
                                            {"start", 0.25},
                                            {"stop", 4},
                                            {"step", 2},
                                            {"scale", "log"}}}}}));
  EXPECT_EQ(sweep.axes.at(0).values, (std::vector<double>{0.25, 0.5, 1, 2, 4}));
}

TEST(SweepExpansion, LogRangeNeedsPositiveEnds) {
  EXPECT_EQ(refusal(quick_sweep({{"axes",
                                  {{{"path", "excitation.acceleration_m_s2"},
                                    {"start", 0},
                                    {"stop", 4},
                                    {"num", 3},
                                    {"scale", "log"}}}}})),
            "/axes/0/start");
}

TEST(SweepExpansion, RepeatsRunEachPointWithConsecutiveSeeds) {
  const std::vector<Job> jobs = expand(
      parse(quick_sweep({{"set", {{"numerics.seed", 7}}},
                         {"repeats", 3},
                         {"axes", {{{"path", "granules.mass_kg"}, {"values", {0.5, 1.0}}}}}})));
  ASSERT_EQ(jobs.size(), 6u);
  EXPECT_EQ(column(jobs, "granules.mass_kg"), (std::vector<double>{0.5, 0.5, 0.5, 1, 1, 1}));
  EXPECT_EQ(column(jobs, "numerics.seed"), (std::vector<double>{7, 8, 9, 7, 8, 9}));
  EXPECT_EQ(jobs[1].record.repeat, 1);
  EXPECT_NE(jobs[0].record.identity, jobs[1].record.identity);
}

TEST(SweepExpansion, SetAppliesToEveryJobAndItsErrorsPointIntoSet) {
  const std::vector<Job> jobs = expand(
      parse(quick_sweep({{"set", {{"numerics.duration_s", 0.05}, {"link.length_m", 0.25}}},
                         {"axes", {{{"path", "granules.mass_kg"}, {"values", {0.5, 1.0}}}}}})));
  EXPECT_EQ(column(jobs, "numerics.duration_s"), (std::vector<double>{0.05, 0.05}));
  EXPECT_EQ(column(jobs, "link.length_m"), (std::vector<double>{0.25, 0.25}));
  std::string message;
  EXPECT_EQ(refusal(quick_sweep({{"set", {{"numerics.duration_s", -1}}}}), &message),
            "/set/numerics.duration_s");
  EXPECT_NE(message.find("accepted"), std::string::npos) << message;
}

TEST(SweepExpansion, SameDescriptionGivesTheSameJobsInTheSameOrder) {
  const json description =
      quick_sweep({{"repeats", 2},
                   {"axes",
                    {{{"path", "granules.mass_kg"}, {"start", 0.2}, {"stop", 1.0}, {"num", 3}},
                     {{"path", "excitation.frequency_Hz"}, {"values", {80, 315}}}}}});
  const std::vector<Job> a = expand(parse(description)), b = expand(parse(description));
  ASSERT_EQ(a.size(), 12u);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].record.identity, b[i].record.identity) << "job " << i;
    EXPECT_EQ(a[i].record.scene_json, b[i].record.scene_json) << "job " << i;
  }
  EXPECT_EQ(parse(description).description_json, parse(description).description_json);
}

TEST(SweepExpansion, MoreJobsThanTheLimitAreRefusedBeforeAnyIsBuilt) {
  std::string message;
  // 200 x 200 = 40000 > the default 10000.
  EXPECT_EQ(refusal(quick_sweep(
                        {{"axes",
                          {{{"path", "granules.mass_kg"}, {"start", 0}, {"stop", 1}, {"num", 200}},
                           {{"path", "excitation.frequency_Hz"},
                            {"start", 80},
                            {"stop", 315},
                            {"num", 200}}}}}),
                    &message),
            "/axes");
  EXPECT_NE(message.find("40000 jobs"), std::string::npos) << message;
  EXPECT_NE(message.find("10000"), std::string::npos) << message;
  EXPECT_EQ(
      refusal(quick_sweep({{"max_jobs", 5},
                           {"repeats", 3},
                           {"axes", {{{"path", "granules.mass_kg"}, {"values", {0.5, 1}}}}}})),
      "/axes");
  // A step that would lay out a billion values is refused by count.
  EXPECT_EQ(
      refusal(quick_sweep(
          {{"axes", {{{"path", "granules.mass_kg"}, {"start", 0}, {"stop", 1}, {"step", 1e-9}}}}})),
      "/axes/0/step");
  EXPECT_EQ(
      refusal(quick_sweep({{"max_jobs", 6},
                           {"repeats", 3},
                           {"axes", {{{"path", "granules.mass_kg"}, {"values", {0.5, 1}}}}}})),
      "(accepted)")
      << "exactly the limit is allowed";
}

TEST(SweepExpansion, UnknownAxisPathIsRefusedWithItsPointerAndTheFieldsThatExist) {
  std::string message;
  EXPECT_EQ(refusal(quick_sweep({{"axes",
                                  {{{"path", "granules.mass_kg"}, {"values", {0.5}}},
                                   {{"path", "granules.mas_kg"}, {"values", {1}}}}}}),
                    &message),
            "/axes/1/path");
  EXPECT_NE(message.find("granules.mas_kg"), std::string::npos) << message;
  EXPECT_NE(message.find("mass_kg"), std::string::npos) << "what is accepted: " << message;
}

TEST(SweepExpansion, NonNumericAxisPathIsRefused) {
  std::string message;
  EXPECT_EQ(
      refusal(quick_sweep({{"axes", {{{"path", "link.model"}, {"values", {1, 2}}}}}}), &message),
      "/axes/0/path");
  EXPECT_NE(message.find("not a number"), std::string::npos) << message;
}

TEST(SweepExpansion, AxesThatUndoEachOtherAreRefused) {
  std::string message;
  // mass_kg and fill_ratio are alternatives: the later axis would erase the earlier.
  EXPECT_EQ(refusal(quick_sweep({{"axes",
                                  {{{"path", "granules.mass_kg"}, {"values", {0.5, 1}}},
                                   {{"path", "granules.fill_ratio"}, {"values", {0.5, 1}}}}}}),
                    &message),
            "/axes/0/path");
  EXPECT_NE(message.find("alternatives"), std::string::npos) << message;
  EXPECT_EQ(refusal(quick_sweep({{"axes",
                                  {{{"path", "link.length_m"}, {"values", {0.2}}},
                                   {{"path", "link.length_m"}, {"values", {0.3}}}}}})),
            "/axes/0/path");
}

TEST(SweepExpansion, OutOfRangeAxisValueIsRefusedAtThatValue) {
  std::string message;
  EXPECT_EQ(
      refusal(quick_sweep({{"axes", {{{"path", "granules.mass_kg"}, {"values", {0.5, -1}}}}}}),
              &message),
      "/axes/0/values/1");
  EXPECT_NE(message.find(">= 0"), std::string::npos) << message;
  // A range value that an integer field cannot take.
  EXPECT_EQ(refusal(quick_sweep(
                {{"axes", {{{"path", "granules.count"}, {"start", 1}, {"stop", 2}, {"num", 3}}}}})),
            "/axes/0");
}

// The scene loader's refusal of an axis value travels as the cause of the sweep's error,
// as data: the axis value's pointer first, then the loader's own field (its pointer in
// the scene, placed under /scene) with its kind, not folded into one message.
TEST(SweepExpansion, ARefusedAxisValueCarriesTheLoadersErrorAsItsCause) {
  try {
    parse(quick_sweep({{"axes", {{{"path", "granules.mass_kg"}, {"values", {0.5, -1}}}}}}));
    FAIL() << "a negative mass was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::refused);
    ASSERT_EQ(e.fields().size(), 2u) << e.what();
    EXPECT_EQ(e.fields()[0].pointer, "/axes/0/values/1");
    EXPECT_NE(e.fields()[0].message.find("granules.mass_kg = -1"), std::string::npos)
        << e.fields()[0].message;
    EXPECT_EQ(e.fields()[1].pointer, "/scene/granules/mass_kg") << "the cause's own pointer";
    EXPECT_NE(e.fields()[1].message.find("below the minimum 0"), std::string::npos)
        << e.fields()[1].message;
    EXPECT_NE(e.fields()[1].accepted.find(">= 0"), std::string::npos) << e.fields()[1].accepted;
    EXPECT_EQ(e.fields()[0].message.find("minimum"), std::string::npos)
        << "the cause is not folded into the first field: " << e.fields()[0].message;
  }
  // An unknown path keeps its own kind (unknown_path: HTTP 422, CLI exit 2).
  try {
    parse(quick_sweep({{"axes", {{{"path", "granules.mas_kg"}, {"values", {0.5}}}}}}));
    FAIL() << "an unknown path was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::unknown_path) << e.what();
    EXPECT_EQ(e.pointer(), "/axes/0/path");
  }
}

TEST(SweepExpansion, MalformedDescriptionsAreRefusedByTheSchema) {
  EXPECT_EQ(refusal(json{{"scene", "x.json"}}), "/name");
  EXPECT_EQ(refusal(quick_sweep({{"combine", "cross"}})), "/combine");
  std::string message;
  EXPECT_EQ(refusal(quick_sweep({{"axes", {{{"path", "granules.mass_kg"}}}}}), &message),
            "/axes/0");
  EXPECT_NE(message.find("neither values nor a range"), std::string::npos) << message;
  EXPECT_EQ(refusal(quick_sweep(
                {{"axes", {{{"path", "granules.mass_kg"}, {"values", {1}}, {"start", 0}}}}})),
            "/axes/0");
  EXPECT_EQ(refusal(quick_sweep({{"scene", "no-such-scene.json"}})), "/scene");
}

TEST(SweepExpansion, SceneMayBeInline) {
  const json scene = json::parse(R"({"kind": "damper", "excitation": {"acceleration_m_s2": 1},
                                     "granules": {"count": 0, "restitution": 0.5}})");
  const std::vector<Job> jobs =
      expand(parse({{"name", "inline"},
                    {"scene", scene},
                    {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", {100, 200}}}}}}));
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(column(jobs, "excitation.frequency_Hz"), (std::vector<double>{100, 200}));
}

// Parse once: the scene file is read when the description is, and its jobs are made from
// that one document. With the file gone after parsing, the jobs are still made, and are
// the jobs of the same sweep over the file itself.
TEST(SweepExpansion, ReadsTheSceneFileOnceAndExpandsWithoutIt) {
  const fs::path dir =
      fs::temp_directory_path() / ("granudamp_parse_once_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  fs::copy_file(kScenes / "quick.json", dir / "quick.json", fs::copy_options::overwrite_existing);
  const json axes = {{{"path", "granules.mass_kg"}, {"values", {0.5, 1.0}}},
                     {{"path", "excitation.frequency_Hz"}, {"values", {200, 230}}}};
  const std::vector<Job> reference = expand(parse(quick_sweep({{"axes", axes}})));
  const Sweep sweep =
      parse_sweep(json({{"name", "test"}, {"scene", "quick.json"}, {"axes", axes}}).dump(), dir);
  fs::remove_all(dir);
  ASSERT_FALSE(fs::exists(dir / "quick.json"));
  const std::vector<Job> jobs = expand(sweep);
  ASSERT_EQ(jobs.size(), reference.size());
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    EXPECT_EQ(jobs[j].record.identity, reference[j].record.identity) << "job " << j;
  }
  EXPECT_NO_THROW(check_runnable(sweep, jobs));
}

// What `granudamp sweep --server` posts: the description with its scene file inline. Read
// back by a server (no file, another directory) it is the same description and jobs.
TEST(SweepExpansion, InlineFormIsTheSameSweep) {
  const Sweep from_file =
      parse(quick_sweep({{"set", {{"granules.friction_wall", 0.25}}},
                         {"axes", {{{"path", "granules.mass_kg"}, {"values", {0.5, 1.0}}}}}}));
  const json posted = json::parse(from_file.inline_json);
  ASSERT_TRUE(posted["scene"].is_object()) << from_file.inline_json;
  const Sweep on_server = parse_sweep(from_file.inline_json, fs::temp_directory_path(), "body");
  EXPECT_EQ(on_server.description_json, from_file.description_json);
  const std::vector<Job> a = expand(from_file), b = expand(on_server);
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(a[1].record.identity, b[1].record.identity);
}

TEST(SweepIdentity, IsTheHashOfTheCanonicalSceneAndTheEngineVersion) {
  const std::vector<Job> jobs = expand(parse(quick_sweep({})));
  ASSERT_EQ(jobs.size(), 1u) << "no axes: the base scene once";
  const Job& job = jobs[0];
  EXPECT_EQ(job.record.scene_json, io::canonical_scene_json(job.scene));
  EXPECT_EQ(job.record.identity, job_identity(job.record.scene_json));
  EXPECT_EQ(job.record.identity,
            results::sha256_hex(job.record.scene_json + "\n" + kEngineVersion));
  // The hash is SHA-256: FIPS 180-4 appendix B's examples.
  EXPECT_EQ(results::sha256_hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(results::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(results::sha256_hex(""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(SweepIdentity, ChangesWithAnySceneFieldAndNotWithKeyOrderOrDefaults) {
  const std::string base = expand(parse(quick_sweep({}))).at(0).record.identity;
  // The same scene written out in full (defaults filled, keys sorted) is the same job.
  const Scene quick = io::load_scene(kScenes / "quick.json");
  EXPECT_EQ(
      base,
      expand(parse({{"name", "x"}, {"scene", io::scene_to_json(quick)}})).at(0).record.identity);
  // Any field changed, however slightly, is another job.
  for (const char* change :
       {"link.length_m=0.3000000001", "granules.friction_wall=0.31", "numerics.seed=2",
        "output.sample_interval_s=0.0002", "effects.rotation=false"}) {
    const io::Override o = io::parse_override(change);
    const std::string key = std::string(change).substr(0, std::string(change).find('='));
    const json set = {{key, o.value}};
    EXPECT_NE(base, expand(parse(quick_sweep({{"set", set}}))).at(0).record.identity) << change;
  }
}

TEST(SweepIdentity, SettleKeyIsSharedAcrossExcitationAndNotAcrossMass) {
  const std::vector<Job> jobs = expand(
      parse(quick_sweep({{"axes",
                          {{{"path", "granules.mass_kg"}, {"values", {0, 0.5, 1.0}}},
                           {{"path", "excitation.acceleration_m_s2"}, {"values", {0.5, 2.0}}}}}})));
  ASSERT_EQ(jobs.size(), 6u);
  EXPECT_EQ(jobs[0].record.settle_key, "") << "no granules: nothing to settle";
  EXPECT_EQ(jobs[2].record.settle_key, jobs[3].record.settle_key);
  EXPECT_NE(jobs[2].record.settle_key, "");
  EXPECT_NE(jobs[2].record.settle_key, jobs[4].record.settle_key);
  EXPECT_NE(jobs[2].record.identity, jobs[3].record.identity);
}

TEST(SweepIdentity, ParametersNameTheSweptPathsAndTheViewsFields) {
  const std::vector<Job> jobs = expand(parse(
      quick_sweep({{"axes", {{{"path", "excitation.acceleration_m_s2"}, {"values", {0.5}}}}}})));
  const auto& parameters = jobs.at(0).record.parameters;
  ASSERT_FALSE(parameters.empty());
  EXPECT_EQ(parameters[0], (std::pair<std::string, double>{"excitation.acceleration_m_s2", 0.5}));
  const auto has = [&](const std::string& path) {
    return std::any_of(parameters.begin(), parameters.end(),
                       [&](const auto& p) { return p.first == path; });
  };
  for (const char* path :
       {"granules.fill_ratio", "granules.diameter_m", "excitation.frequency_Hz", "link.length_m",
        "granules.friction_wall", "granules.friction_granule", "numerics.seed"}) {
    EXPECT_TRUE(has(path)) << path;
  }
  EXPECT_FALSE(has("granules.mass_kg")) << "quick.json gives a fill ratio, not a mass";
}

}  // namespace
}  // namespace granudamp::sweeper
