// Scene files, overrides, canonical JSON, results as JSON/CSV and VTK snapshots
// (engine/io). The schema is schemas/scene.schema.json; its words are pinned here.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "engine/error.hpp"
#include "engine/io/result_json.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/io/vtk.hpp"
#include "jsonschema/validator.hpp"

namespace granudamp::io {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const fs::path kSource = GRANUDAMP_SOURCE_DIR;
const fs::path kExamples = kSource / "examples" / "scenes";

json read_json(const fs::path& file) {
  std::ifstream in(file);
  return json::parse(in);
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<fs::path> example_scenes() {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(kExamples)) {
    if (entry.path().extension() == ".json") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// A damper scene with only what has no default.
const char* const kMinimalDamper = R"({
  "kind": "damper",
  "excitation": {"acceleration_m_s2": 1.0},
  "granules": {"fill_ratio": 1.0, "restitution": 0.04}
})";

// A particle scene with only what has no default, its one material named "m".
const char* const kMinimalParticles = R"({
  "kind": "particles",
  "materials": {"m": {"youngs_modulus_Pa": 2.06e11, "poisson_ratio": 0.3,
                      "density_kg_m3": 7850, "damping_alpha": 0}},
  "particles": [{"material": "m", "diameter_m": 0.01, "position_m": [0, 0, 0]}]
})";

const char* const kTwoSteelSpheresAndAWall = R"({
  "kind": "particles",
  "materials": {"steel": {"youngs_modulus_Pa": 2.06e11, "poisson_ratio": 0.3,
                          "density_kg_m3": 7850, "restitution": 0.9}},
  "particles": [
    {"material": "steel", "diameter_m": 0.01, "position_m": [0, 0, 0.006]},
    {"material": "steel", "diameter_m": 0.01, "position_m": [0, 0, 0.017]}
  ],
  "walls": [{"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1], "material": "steel"}]
})";

std::vector<Override> sets(std::initializer_list<const char*> assignments) {
  std::vector<Override> out;
  for (const char* a : assignments) out.push_back(parse_override(a));
  return out;
}

// The Error that loading `text` with `assignments` throws; fails the test if none.
Error load_error(const std::string& text, std::initializer_list<const char*> assignments = {}) {
  try {
    parse_scene(text, sets(assignments));
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "loading did not fail";
  return Error("", "");
}

json canonical(const std::string& text, std::initializer_list<const char*> assignments = {}) {
  return scene_to_json(parse_scene(text, sets(assignments)));
}

// Calls visit(pointer, schema) for every location of a `kind` scene that the schema
// defines, following $ref; array items appear as index 0, named entries as "m".
void walk_schema(const json& root, const json& schema, const std::string& pointer,
                 const std::function<void(const std::string&, const json&)>& visit) {
  if (auto ref = schema.find("$ref"); ref != schema.end()) {
    walk_schema(root, root.at(json::json_pointer(ref->get<std::string>().substr(1))), pointer,
                visit);
    return;
  }
  visit(pointer, schema);
  if (auto properties = schema.find("properties"); properties != schema.end()) {
    for (const auto& [name, sub] : properties->items())
      walk_schema(root, sub, pointer + "/" + name, visit);
  }
  if (auto items = schema.find("items"); items != schema.end())
    walk_schema(root, *items, pointer + "/0", visit);
  if (auto named = schema.find("additionalProperties");
      named != schema.end() && named->is_object()) {
    walk_schema(root, *named, pointer + "/m", visit);
  }
}

const json& scene_schema() {
  static const json schema = read_json(kSource / "schemas" / "scene.schema.json");
  return schema;
}

void walk_kind(const std::string& kind,
               const std::function<void(const std::string&, const json&)>& visit) {
  walk_schema(scene_schema(), scene_schema()["definitions"][kind], "", visit);
}

// ----------------------------------------------------------------------------------------
// Example scenes

TEST(ExampleScenes, EveryExampleLoads) {
  const std::vector<fs::path> files = example_scenes();
  ASSERT_GE(files.size(), 7u);
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.filename().string());
    EXPECT_NO_THROW(load_scene(file));
  }
}

TEST(ExampleScenes, TheWholeSchemaAcceptsEveryExample) {
  const jsonschema::Validator validator(scene_schema());
  for (const fs::path& file : example_scenes()) {
    SCOPED_TRACE(file.filename().string());
    EXPECT_TRUE(validator.validate(read_json(file)).empty());
  }
}

TEST(ExampleScenes, PaperPresetsHoldTable1) {
  // Table 1 of the paper; docs/model.md "Link dynamics" for the calibrated c.
  const auto table1 = std::get<DamperScene>(load_scene(kExamples / "paper-table1.json"));
  EXPECT_EQ(table1.link.mass_kg, 18.0);
  EXPECT_EQ(table1.link.stiffness_N_per_m, 3.76e7);
  EXPECT_EQ(table1.link.damping_Ns_per_m, 4.8e3);
  EXPECT_EQ(table1.excitation.frequency_Hz, 230.0);
  EXPECT_EQ(table1.excitation.acceleration_m_s2, 1.0);
  EXPECT_EQ(table1.granules.fill_ratio, 1.0);
  EXPECT_EQ(table1.granules.diameter_m, 3e-3);
  EXPECT_EQ(table1.granules.material.density_kg_m3, 11.4e3);
  EXPECT_EQ(table1.granules.material.restitution, 0.04);
  EXPECT_EQ(table1.granules.material.friction, 0.3);
  EXPECT_EQ(table1.granules.friction_wall, 0.3);
  EXPECT_EQ(table1.numerics.time_step_s, 2e-7);
  EXPECT_EQ(table1.numerics.duration_s, 0.5);

  const auto calibrated = std::get<DamperScene>(load_scene(kExamples / "paper-calibrated.json"));
  // 20 log10 |k + icw| / |k - m w^2 + icw| = 19.8 dB at 230 Hz solved for c: 2676.485.
  EXPECT_NEAR(calibrated.link.damping_Ns_per_m, 2676.485, 1e-3);
  json a = scene_to_json(table1), b = scene_to_json(calibrated);
  a["link"].erase("damping_Ns_per_m");
  b["link"].erase("damping_Ns_per_m");
  EXPECT_EQ(a, b) << "the presets differ only in c";
}

// ----------------------------------------------------------------------------------------
// Defaults

TEST(SceneDefaults, SchemaDefaultsAreWhatLoadingFillsIn) {
  for (const auto& [kind, text] :
       {std::pair{"damper", kMinimalDamper}, {"particles", kMinimalParticles}}) {
    // numerics.stop is an optional object (absent: no rule), so its fields' defaults are
    // what loading fills in once the object is given with its one required field; a
    // particle scene refuses it (its own test below).
    const bool damper = std::string(kind) == "damper";
    const json filled = damper ? canonical(text, {"numerics.stop={\"rule\": \"steady\"}"})
                               : canonical(text);
    int defaults = 0;
    walk_kind(kind, [&](const std::string& pointer, const json& schema) {
      if (!schema.contains("default")) return;
      if (!damper && pointer.starts_with("/numerics/stop/")) return;
      ++defaults;
      SCOPED_TRACE(std::string(kind) + " " + pointer);
      ASSERT_TRUE(filled.contains(json::json_pointer(pointer)));
      EXPECT_EQ(filled.at(json::json_pointer(pointer)), schema["default"]);
    });
    EXPECT_GT(defaults, 20) << kind;
  }
}

TEST(SceneDefaults, LoadingFillsTheStructDefaults) {
  const json filled = canonical(kMinimalDamper);
  const json structs = scene_to_json(DamperScene{});
  for (const char* section : {"link", "wall", "effects", "numerics", "contact", "output"}) {
    EXPECT_EQ(filled[section], structs[section]) << section;
  }
  EXPECT_EQ(filled["excitation"]["frequency_Hz"], structs["excitation"]["frequency_Hz"]);
  for (const char* field : {"packing", "diameter_m", "friction_wall"}) {
    EXPECT_EQ(filled["granules"][field], structs["granules"][field]) << field;
  }
}

TEST(SceneDefaults, GranuleMaterialDefaultsToTable1Lead) {
  // GranulesSpec::material is zero-initialised in engine/scene.hpp; a scene file gets
  // Table 1's lead: E = 14.0e9 Pa, nu = 0.39, 11.4e3 kg/m^3, mu2 = 0.3.
  const auto scene = std::get<DamperScene>(parse_scene(kMinimalDamper));
  EXPECT_EQ(scene.granules.material.youngs_modulus_Pa, 14.0e9);
  EXPECT_EQ(scene.granules.material.poisson_ratio, 0.39);
  EXPECT_EQ(scene.granules.material.density_kg_m3, 11.4e3);
  EXPECT_EQ(scene.granules.material.friction, 0.3);
  EXPECT_EQ(scene.granules.material.rolling_friction, 0.0);
}

TEST(SceneDefaults, TimeStepAutoIsAnEmptyOptional) {
  const auto scene =
      std::get<DamperScene>(parse_scene(kMinimalDamper, sets({"numerics.time_step_s=auto"})));
  EXPECT_FALSE(scene.numerics.time_step_s.has_value());
  const auto fixed =
      std::get<DamperScene>(parse_scene(kMinimalDamper, sets({"numerics.time_step_s=2e-7"})));
  EXPECT_EQ(fixed.numerics.time_step_s, 2e-7);
}

// ----------------------------------------------------------------------------------------
// Canonical JSON

TEST(CanonicalJson, SameSceneGivesTheSameBytes) {
  for (const fs::path& file : example_scenes()) {
    SCOPED_TRACE(file.filename().string());
    const std::string once = canonical_scene_json(load_scene(file));
    EXPECT_EQ(once, canonical_scene_json(load_scene(file)));
    EXPECT_EQ(once, canonical_scene_json(parse_scene(once))) << "canonical JSON reloads to itself";
  }
}

TEST(CanonicalJson, IndependentOfKeyOrderDefaultsAndDescription) {
  const std::string reordered = R"({
    "granules": {"restitution": 0.04, "fill_ratio": 1},
    "description": "only for the reader",
    "excitation": {"acceleration_m_s2": 1},
    "numerics": {"seed": 1, "time_step_s": "auto"},
    "kind": "damper"
  })";
  EXPECT_EQ(canonical_scene_json(parse_scene(kMinimalDamper)),
            canonical_scene_json(parse_scene(reordered)));
}

TEST(CanonicalJson, KeysAreSortedAndEveryFieldPresent) {
  const std::string text = canonical_scene_json(parse_scene(kMinimalDamper));
  EXPECT_LT(text.find("\"contact\""), text.find("\"effects\""));
  EXPECT_LT(text.find("\"effects\""), text.find("\"excitation\""));
  const json j = json::parse(text);
  EXPECT_EQ(j["numerics"]["steady_state_cycles"], 10);
  EXPECT_EQ(j["link"]["model"], "base-excited");
  EXPECT_FALSE(j.contains("description"));
  EXPECT_FALSE(j["granules"].contains("count")) << "alternatives stay as given";
}

TEST(CanonicalJson, DiffersWhenThePhysicsDiffers) {
  EXPECT_NE(
      canonical_scene_json(parse_scene(kMinimalDamper)),
      canonical_scene_json(parse_scene(kMinimalDamper, sets({"granules.friction_wall=0.15"}))));
}

TEST(CanonicalJson, WallNormalsAreNormalisedOnce) {
  const json scaled = canonical(kTwoSteelSpheresAndAWall, {"walls.0.normal=[0,3,4]"});
  EXPECT_EQ(scaled["walls"][0]["normal"], json::array({0.0, 0.6, 0.8}));
  const std::string text = scaled.dump();
  EXPECT_EQ(text, canonical_scene_json(parse_scene(text))) << "a unit normal is kept bit for bit";
}

// ----------------------------------------------------------------------------------------
// Loading errors: pointer, what was wrong, what would be accepted

TEST(SceneErrors, OutOfRangeNamesTheRangeAndTheUnit) {
  const Error e = load_error(kMinimalDamper, {"granules.fill_ratio=0.5", "granules.mass_kg=-1"});
  EXPECT_EQ(e.pointer(), "/granules/mass_kg");
  EXPECT_NE(std::string(e.what()).find("-1"), std::string::npos) << e.what();
  EXPECT_NE(
      std::string(e.what()).find("(accepted: number >= 0, kg; from --set granules.mass_kg=-1)"),
      std::string::npos)
      << e.what();
}

TEST(SceneErrors, BoundsInWordsForEachKindOfRange) {
  const std::pair<const char*, const char*> cases[] = {
      {"granules.restitution=1.5", "accepted: number in (0, 1]"},
      {"granules.poisson_ratio=0.7", "accepted: number in (-1, 0.5]"},
      {"link.length_m=0", "accepted: number > 0, m"},
      {"excitation.frequency_Hz=-230", "accepted: number > 0, Hz"},
      {"link.stiffness_N_per_m=0", "accepted: number > 0, N/m"},
      {"link.damping_Ns_per_m=-1", "accepted: number >= 0, N s/m"},
      {"granules.density_kg_m3=0", "accepted: number > 0, kg/m^3"},
      {"numerics.steady_state_cycles=0", "accepted: integer in [1, 2147483647]"},
      {"numerics.time_step_s=-1e-7", "accepted: number > 0 or \"auto\", s"},
      {"contact.normal_tension=clamp", "accepted: one of \"allow\", \"clip\""},
      {"effects.gravity=yes", "accepted: true or false"},
  };
  for (const auto& [assignment, accepted] : cases) {
    SCOPED_TRACE(assignment);
    const Error e = load_error(kMinimalDamper, {assignment});
    EXPECT_NE(std::string(e.what()).find(accepted), std::string::npos) << e.what();
  }
}

TEST(SceneErrors, WrongTypeIsRefused) {
  const Error e = load_error(kMinimalDamper, {"granules.fill_ratio=full"});
  EXPECT_EQ(e.pointer(), "/granules/fill_ratio");
  EXPECT_NE(std::string(e.what()).find("accepted: number in [0, 1]"), std::string::npos)
      << e.what();
  const Error integer = load_error(kMinimalDamper, {"granules.count=1.5"});
  EXPECT_EQ(integer.pointer(), "/granules/count");
  EXPECT_NE(std::string(integer.what()).find("integer"), std::string::npos) << integer.what();
}

// An unknown field in the file: the validator's list of the object's fields travels as
// the error field's `accepted`, not as words inside its message.
TEST(SceneErrors, UnknownFieldCarriesTheFieldsOfItsObjectAsData) {
  const Error e = load_error(R"({
    "kind": "damper",
    "excitation": {"acceleration_m_s2": 1.0},
    "granules": {"fill_ratio": 1.0, "restitution": 0.04, "mas_kg": 1}
  })");
  ASSERT_EQ(e.fields().size(), 1u) << e.what();
  EXPECT_EQ(e.fields()[0].pointer, "/granules/mas_kg");
  EXPECT_EQ(e.fields()[0].message, R"(unknown field "mas_kg")");
  EXPECT_NE(e.fields()[0].accepted.find("mass_kg"), std::string::npos) << e.fields()[0].accepted;
  EXPECT_EQ(e.fields()[0].message.find("accepted"), std::string::npos) << e.fields()[0].message;
}

TEST(SceneErrors, UnknownSetPathListsTheFieldsOfItsParent) {
  const Error e = load_error(kMinimalDamper, {"granules.mas_kg=1"});
  EXPECT_EQ(e.pointer(), "/granules/mas_kg");
  const std::string what = e.what();
  EXPECT_NE(what.find("is not a field of a damper scene"), std::string::npos) << what;
  EXPECT_NE(what.find("mass_kg"), std::string::npos) << what;
  EXPECT_NE(what.find("from --set granules.mas_kg=1"), std::string::npos) << what;
  EXPECT_EQ(load_error(kMinimalDamper, {"granulez.mass_kg=1"}).pointer(), "/granulez/mass_kg");
  EXPECT_EQ(load_error(kMinimalDamper, {"granules.mass_kg.x=1"}).pointer(), "/granules/mass_kg/x");
  EXPECT_EQ(load_error(kMinimalDamper, {"materials.m.friction=1"}).pointer(),
            "/materials/m/friction")
      << "a particle-scene field in a damper scene";
}

TEST(SceneErrors, SetIndexBeyondTheArrayIsRefused) {
  const Error e = load_error(kTwoSteelSpheresAndAWall, {"particles.2.diameter_m=0.01"});
  EXPECT_EQ(e.pointer(), "/particles/2");
  EXPECT_NE(std::string(e.what()).find("accepted: an index from 0 to 1"), std::string::npos)
      << e.what();
}

TEST(SceneErrors, MalformedAssignmentIsRefused) {
  EXPECT_THROW(parse_override("granules.mass_kg"), Error);
  EXPECT_THROW(parse_override("=1"), Error);
  EXPECT_THROW(parse_override("granules..mass_kg=1"), Error);
  EXPECT_THROW(parse_override("/granules/x~2=1"), Error);
}

TEST(SceneErrors, ConflictingAlternativesInTheFile) {
  const Error e = load_error(R"({"kind": "damper",
      "excitation": {"acceleration_m_s2": 1, "amplitude_m": 4.69e-7},
      "granules": {"count": 100, "restitution": 0.04}})");
  EXPECT_EQ(e.pointer(), "/excitation");
  EXPECT_NE(std::string(e.what()).find("accepted: exactly one of acceleration_m_s2, amplitude_m"),
            std::string::npos)
      << e.what();
}

TEST(SceneErrors, MissingAlternative) {
  const Error e = load_error(R"({"kind": "damper", "excitation": {"acceleration_m_s2": 1},
      "granules": {"count": 100}})");
  EXPECT_EQ(e.pointer(), "/granules");
  EXPECT_NE(std::string(e.what()).find("gives none of restitution, damping_alpha"),
            std::string::npos)
      << e.what();
}

TEST(SceneErrors, UnknownMaterialListsTheKnownOnes) {
  const Error e = load_error(kTwoSteelSpheresAndAWall, {"particles.1.material=steal"});
  EXPECT_EQ(e.pointer(), "/particles/1/material");
  EXPECT_NE(std::string(e.what()).find("\"steal\""), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("accepted: a key of /materials: one of \"steel\""),
            std::string::npos)
      << e.what();
  EXPECT_EQ(load_error(kTwoSteelSpheresAndAWall, {"walls.0.material=iron"}).pointer(),
            "/walls/0/material");
}

TEST(SceneErrors, ZeroNormalIsRefused) {
  const Error e = load_error(kTwoSteelSpheresAndAWall, {"walls.0.normal=[0,0,0]"});
  EXPECT_EQ(e.pointer(), "/walls/0/normal");
  EXPECT_NE(std::string(e.what()).find("non-zero"), std::string::npos) << e.what();
}

TEST(SceneErrors, RepeatedMaterialPairIsRefused) {
  std::string text = kTwoSteelSpheresAndAWall;
  text.insert(text.rfind('}'), R"(, "pairs": [{"a": "steel", "b": "steel", "restitution": 0.5},
                                               {"a": "steel", "b": "steel", "friction": 0.1}])");
  EXPECT_EQ(load_error(text).pointer(), "/pairs/1");
}

TEST(SceneErrors, MalformedJsonGivesLineAndColumn) {
  const Error e = load_error("{\n  \"kind\": \"damper\",\n  \"link\": {\"length_m\": 0.3,}\n}");
  EXPECT_EQ(e.pointer(), "");
  // The '}' after the trailing comma: line 3, column 28.
  EXPECT_NE(std::string(e.what()).find("line 3, column 28"), std::string::npos) << e.what();
}

TEST(SceneErrors, RepeatedKeyIsRefused) {
  const Error e = load_error(R"({"kind": "particles", "materials": {}, "particles": [
      {"material": "m", "diameter_m": 0.01, "diameter_m": 0.02, "position_m": [0, 0, 0]}]})");
  EXPECT_EQ(e.pointer(), "/particles/0/diameter_m");
}

TEST(SceneErrors, KindIsRequiredAndKnown) {
  EXPECT_EQ(load_error(R"({"link": {}})").pointer(), "/kind");
  const Error e = load_error(R"({"kind": "shaker"})");
  EXPECT_EQ(e.pointer(), "/kind");
  EXPECT_NE(std::string(e.what()).find("\"damper\", \"particles\""), std::string::npos) << e.what();
  EXPECT_EQ(load_error("[1, 2]").pointer(), "");
}

TEST(SceneErrors, UnknownFieldInTheFile) {
  const Error e = load_error(R"({"kind": "damper", "excitation": {"acceleration_m_s2": 1},
      "granules": {"fill_ratio": 1, "restitution": 0.04, "colour": "grey"}})");
  EXPECT_TRUE(e.pointer() == "/granules/colour" || e.pointer() == "/granules") << e.what();
  EXPECT_NE(std::string(e.what()).find("friction_granule"), std::string::npos) << e.what();
}

TEST(SceneErrors, MissingPackingFileIsFoundBeforeTheRun) {
  const fs::path dir = fs::temp_directory_path() / "granudamp_scene_io_test";
  fs::create_directories(dir);
  std::ofstream(dir / "scene.json") << R"({"kind": "damper", "excitation": {"acceleration_m_s2": 1},
      "granules": {"packing_file": "pack.csv", "restitution": 0.04}})";
  try {
    load_scene(dir / "scene.json");
    ADD_FAILURE() << "a missing packing file was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/granules/packing_file");
  }
  std::ofstream(dir / "pack.csv") << "0 0 0.01 0.0015\n";
  const auto scene = std::get<DamperScene>(load_scene(dir / "scene.json"));
  EXPECT_EQ(fs::path(scene.granules.packing_file), (dir / "pack.csv").lexically_normal())
      << "relative to the scene file";
  fs::remove_all(dir);
}

TEST(SceneErrors, SchemaDirectoryComesFromTheEnvironment) {
  ASSERT_EQ(setenv("GRANUDAMP_SCHEMA_DIR", "/nonexistent/schemas", 1), 0);
  try {
    parse_scene(kMinimalDamper);
    ADD_FAILURE() << "no schema, yet the scene loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/schemas"), std::string::npos) << e.what();
    // The installation's fault, not the scene's (CLI exit 1, HTTP 500), the reader's error
    // as the cause.
    EXPECT_EQ(e.kind(), ErrorKind::failed);
    ASSERT_EQ(e.fields().size(), 2u) << e.what();
    EXPECT_NE(e.fields()[0].message.find("is unusable (set GRANUDAMP_SCHEMA_DIR"),
              std::string::npos)
        << e.what();
    EXPECT_NE(e.fields()[1].message.find("cannot read scene schema"), std::string::npos)
        << e.what();
  }
  ASSERT_EQ(setenv("GRANUDAMP_SCHEMA_DIR", (kSource / "schemas").c_str(), 1), 0);
  EXPECT_NO_THROW(parse_scene(kMinimalDamper));
  unsetenv("GRANUDAMP_SCHEMA_DIR");
}

TEST(SceneErrors, ASchemaThatIsNotJsonIsTheInstallationsFaultWithTheReadersPositionAsItsCause) {
  const fs::path dir =
      fs::temp_directory_path() / ("granudamp_broken_schema_" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "scene.schema.json") << "{\"type\": \"object\",\n \"properties\": }\n";
  ASSERT_EQ(setenv("GRANUDAMP_SCHEMA_DIR", dir.c_str(), 1), 0);
  try {
    parse_scene(kMinimalDamper);
    ADD_FAILURE() << "a schema that is not JSON was used";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::failed);
    ASSERT_EQ(e.fields().size(), 2u) << e.what();
    EXPECT_NE(e.fields()[0].message.find((dir / "scene.schema.json").string() + " is unusable"),
              std::string::npos)
        << e.what();
    EXPECT_NE(e.fields()[1].message.find("at line 2, column"), std::string::npos) << e.what();
  }
  unsetenv("GRANUDAMP_SCHEMA_DIR");
  fs::remove_all(dir);
}

// ----------------------------------------------------------------------------------------
// Overrides

TEST(Overrides, ValuesAreJsonOrABareWord) {
  const auto scene = std::get<DamperScene>(
      parse_scene(kMinimalDamper, sets({"effects.gravity=false", "contact.normal_tension=allow",
                                        "numerics.integrator=\"symplectic-euler\"",
                                        "numerics.seed=42", "link.model=two-isolator"})));
  EXPECT_FALSE(scene.effects.gravity);
  EXPECT_EQ(scene.contact.normal_tension, NormalTension::allow);
  EXPECT_EQ(scene.numerics.integrator, IntegratorKind::symplectic_euler);
  EXPECT_EQ(scene.numerics.seed, 42u);
  EXPECT_EQ(scene.link.model, LinkModel::two_isolator);
}

TEST(Overrides, CreatesMissingSectionsAndAcceptsPointers) {
  const json j = canonical(kMinimalDamper, {"wall.restitution=0.5", "/link/length_m=0.2"});
  EXPECT_EQ(j["wall"]["restitution"], 0.5);
  EXPECT_EQ(j["link"]["length_m"], 0.2);
}

TEST(Overrides, LaterSetWins) {
  EXPECT_EQ(
      canonical(kMinimalDamper, {"link.length_m=0.2", "link.length_m=0.4"})["link"]["length_m"],
      0.4);
}

TEST(Overrides, ReplaceTheirAlternatives) {
  const auto damper = [](std::initializer_list<const char*> a) {
    return canonical(kMinimalDamper, a);
  };
  json j = damper({"granules.mass_kg=1.45"});
  EXPECT_EQ(j["granules"]["mass_kg"], 1.45);
  EXPECT_FALSE(j["granules"].contains("fill_ratio"));
  j = damper({"granules.count=1000"});
  EXPECT_EQ(j["granules"]["count"], 1000);
  EXPECT_FALSE(j["granules"].contains("fill_ratio"));
  j = damper({"granules.packing_file=pack.csv"});
  EXPECT_EQ(j["granules"]["packing_file"], "pack.csv");
  EXPECT_FALSE(j["granules"].contains("fill_ratio"));
  j = damper({"granules.damping_alpha=0.04"});
  EXPECT_EQ(j["granules"]["damping_alpha"], 0.04);
  EXPECT_FALSE(j["granules"].contains("restitution"));
  j = damper({"excitation.amplitude_m=4.69e-7"});
  EXPECT_EQ(j["excitation"]["amplitude_m"], 4.69e-7);
  EXPECT_FALSE(j["excitation"].contains("acceleration_m_s2"));

  j = canonical(kMinimalParticles, {"materials.m.restitution=0.5"});
  EXPECT_EQ(j["materials"]["m"]["restitution"], 0.5);
  EXPECT_FALSE(j["materials"]["m"].contains("damping_alpha"));
}

TEST(Overrides, SchemaStatesTheSameAlternativeGroups) {
  // The loader's table of "exactly one of" groups (scene_json.cpp) must be the schema's
  // oneOf-of-required groups; Overrides.ReplaceTheirAlternatives covers each of these.
  const std::set<std::pair<std::string, std::vector<std::string>>> expected = {
      {"/excitation", {"acceleration_m_s2", "amplitude_m"}},
      {"/granules", {"count", "mass_kg", "fill_ratio", "packing_file"}},
      {"/granules", {"restitution", "damping_alpha"}},
      {"/materials/m", {"restitution", "damping_alpha"}},
  };
  std::set<std::pair<std::string, std::vector<std::string>>> found;
  const auto collect = [&](const std::string& pointer, const json& schema) {
    std::vector<json> groups;
    if (schema.contains("oneOf")) groups.push_back(schema["oneOf"]);
    for (const json& part : schema.value("allOf", json::array())) {
      if (part.contains("oneOf")) groups.push_back(part["oneOf"]);
    }
    for (const json& group : groups) {
      std::vector<std::string> members;
      for (const json& alternative : group) {
        if (alternative.contains("required")) members.push_back(alternative["required"][0]);
      }
      if (members.size() == group.size()) found.emplace(pointer, members);
    }
  };
  walk_kind("damper", collect);
  walk_kind("particles", collect);
  EXPECT_EQ(found, expected);
}

// ----------------------------------------------------------------------------------------
// The schema itself

TEST(SceneSchema, EveryFieldIsDescribed) {
  for (const char* kind : {"damper", "particles"}) {
    walk_kind(kind, [&](const std::string& pointer, const json& schema) {
      if (pointer.empty() || pointer.ends_with("/0") || pointer.ends_with("/m")) return;
      EXPECT_TRUE(schema.contains("description")) << kind << " " << pointer;
    });
  }
}

TEST(SceneSchema, EveryScalarNumberHasAPhysicalRange) {
  // Coordinates and vector components have no physical bound; everything else does.
  const std::set<std::string> unbounded = {
      "/particles/0/position_m/0", "/particles/0/velocity_m_s/0",
      "/particles/0/angular_velocity_rad_s/0", "/walls/0/point_m/0", "/walls/0/normal/0"};
  for (const char* kind : {"damper", "particles"}) {
    walk_kind(kind, [&](const std::string& pointer, const json& schema) {
      std::vector<json> numbers;
      if (schema.value("type", "") == "number" || schema.value("type", "") == "integer")
        numbers.push_back(schema);
      for (const json& alternative : schema.value("oneOf", json::array())) {
        if (alternative.value("type", "") == "number") numbers.push_back(alternative);
      }
      for (const json& number : numbers) {
        if (unbounded.contains(pointer)) continue;
        EXPECT_TRUE(number.contains("minimum") || number.contains("exclusiveMinimum"))
            << kind << " " << pointer;
      }
    });
  }
}

TEST(SceneSchema, DocsListEveryField) {
  const std::string docs = read_text(kSource / "docs" / "scenes.md");
  for (const char* kind : {"damper", "particles"}) {
    walk_kind(kind, [&](const std::string& pointer, const json&) {
      if (pointer.empty() || pointer.ends_with("/0") || pointer.ends_with("/m")) return;
      // /particles/0/position_m is documented as `particles[].position_m`.
      std::string dotted = pointer.substr(1);
      for (const auto& [from, to] : {std::pair{"/0/", "[]."}, {"/m/", "[name]."}, {"/", "."}}) {
        for (std::size_t at; (at = dotted.find(from)) != std::string::npos;) {
          dotted.replace(at, std::string(from).size(), to);
        }
      }
      EXPECT_NE(docs.find("`" + dotted + "`"), std::string::npos) << dotted;
    });
  }
}

// ----------------------------------------------------------------------------------------
// Results

DamperResult sample_damper_result() {
  DamperResult r;
  r.model = "base-excited";
  r.frequency_Hz = 230;
  r.transmissibility_dB = 15.2;
  r.bare_transmissibility_dB = 19.8;
  r.damping_effect_dB = 4.6;
  r.link_amplitude_m = 2.69e-6;
  r.granule_count = 17994;
  r.steady_state_reached = true;
  r.steady_state_time_s = 0.45;
  r.contact_force_amplitude_N = {1.0, 2.0, 3.0, 6.0};
  r.stats.steps = 2500000;
  r.stats.time_step_s = 2e-7;
  r.series = {{0.0, 1e-7, 2e-7, 0.1, 0.2, 0.3}, {1e-4, -1.5e-7, 0.1 + 0.2, 1e300, -0.0, 7.0}};
  return r;
}

TEST(ResultJson, DamperResultUsesTheResultNames) {
  const json j = result_to_json(sample_damper_result());
  EXPECT_EQ(j["transmissibility_dB"], 15.2);
  EXPECT_EQ(j["bare_transmissibility_dB"], 19.8);
  EXPECT_EQ(j["damping_effect_dB"], 4.6);
  EXPECT_EQ(j["granule_count"], 17994);
  EXPECT_EQ(j["steady_state"], (json{{"reached", true}, {"time_s", 0.45}}));
  EXPECT_EQ(j["contact_force_amplitude_N"],
            (json{{"floor", 1.0}, {"ceiling", 2.0}, {"wall", 3.0}, {"total", 6.0}}));
  EXPECT_EQ(j["steps"], 2500000);
  EXPECT_EQ(j["time_step_s"], 2e-7);
  EXPECT_EQ(j["engine_version"], kEngineVersion);
  for (const char* key :
       {"link_amplitude_m", "excitation_amplitude_m", "frequency_Hz", "granule_mass_kg",
        "simulated_time_s", "wall_time_s", "particle_steps_per_s", "energy", "effects", "settle"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_FALSE(j.contains("series")) << "the series goes to series.csv";
  EXPECT_FALSE(j.contains("apparent_mass_kg")) << "only the prescribed model has it";
}

TEST(ResultJson, PrescribedModelReportsApparentMass) {
  DamperResult r = sample_damper_result();
  r.apparent_mass_kg = 1.2;
  r.apparent_mass_phase_deg = -30;
  r.dissipated_power_W = 0.01;
  const json j = result_to_json(r);
  EXPECT_EQ(j["apparent_mass_kg"], 1.2);
  EXPECT_EQ(j["apparent_mass_phase_deg"], -30.0);
  EXPECT_EQ(j["dissipated_power_W"], 0.01);
}

TEST(ResultJson, SteadyStateNotReachedHasNullTime) {
  DamperResult r = sample_damper_result();
  r.steady_state_reached = false;
  r.steady_state_time_s.reset();
  EXPECT_TRUE(result_to_json(r)["steady_state"]["time_s"].is_null());
}

TEST(ResultJson, NeverEmitsNaN) {
  DamperResult r = sample_damper_result();
  r.energy.relative_balance_error = std::nan("");
  try {
    result_to_json(r);
    ADD_FAILURE() << "NaN was written";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "") << "a failed run, not bad input";
    EXPECT_NE(std::string(e.what()).find("/energy/relative_balance_error"), std::string::npos)
        << e.what();
  }
  r = sample_damper_result();
  r.transmissibility_dB = std::numeric_limits<double>::infinity();
  EXPECT_THROW(result_to_json(r), Error);
}

TEST(ResultJson, ParticleResultKeepsInputOrderAndNamesWalls) {
  ParticleResult r;
  r.particles = {{Vec3(1, 2, 3), Vec3(4, 5, 6), Vec3(7, 8, 9)},
                 {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()}};
  ContactEvent pair;
  pair.a = 0;
  pair.b = 1;
  pair.peak_overlap_m = 2.84e-6;
  pair.ended = true;
  ContactEvent wall;
  wall.a = 1;
  wall.wall = 0;
  r.contacts = {pair, wall};
  const json j = result_to_json(r);
  EXPECT_EQ(j["particles"][0]["position_m"], json::array({1.0, 2.0, 3.0}));
  EXPECT_EQ(j["particles"][0]["velocity_m_s"], json::array({4.0, 5.0, 6.0}));
  EXPECT_EQ(j["particles"][0]["angular_velocity_rad_s"], json::array({7.0, 8.0, 9.0}));
  EXPECT_EQ(j["contacts"][0]["b"], 1);
  EXPECT_FALSE(j["contacts"][0].contains("wall"));
  EXPECT_EQ(j["contacts"][0]["peak_overlap_m"], 2.84e-6);
  EXPECT_EQ(j["contacts"][0]["ended"], true);
  EXPECT_EQ(j["contacts"][1]["wall"], 0);
  EXPECT_FALSE(j["contacts"][1].contains("b"));
  for (const char* key : {"start_s", "duration_s", "peak_normal_force_N"}) {
    EXPECT_TRUE(j["contacts"][1].contains(key)) << key;
  }
}

TEST(SeriesCsv, HeaderAndExactNumbers) {
  const DamperResult r = sample_damper_result();
  std::ostringstream csv;
  write_series_csv(csv, r.series);
  std::istringstream lines(csv.str());
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "t_s,z1_m,z2_m,floor_force_N,ceiling_force_N,wall_force_N");
  std::vector<std::vector<double>> rows;
  while (std::getline(lines, line)) {
    std::vector<double> row;
    std::istringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  ASSERT_EQ(rows.size(), 2u);
  // Shortest round-trip text: every double reads back bit for bit.
  EXPECT_EQ(rows[1], (std::vector<double>{1e-4, -1.5e-7, 0.1 + 0.2, 1e300, -0.0, 7.0}));
}

TEST(SeriesCsv, RefusesNonFiniteSamples) {
  std::ostringstream csv;
  EXPECT_THROW(write_series_csv(csv, {{0, 0, 0, std::nan(""), 0, 0}}), Error);
}

// ----------------------------------------------------------------------------------------
// VTK

TEST(Vtk, SnapshotsAndCollection) {
  const fs::path dir = fs::temp_directory_path() / "granudamp_vtk_test";
  fs::remove_all(dir);
  const std::vector<Vec3> position = {Vec3(0, 0, 0), Vec3(0.003, 0, 0)};
  const std::vector<Vec3> velocity = {Vec3(1, 0, 0), Vec3(0, -1, 0)};
  const std::vector<double> radius = {0.0015, 0.0015};
  const std::vector<int> contacts = {1, 1};
  {
    SnapshotWriter writer(dir);
    for (double t : {0.0, 1e-4}) {
      Snapshot s;
      s.t_s = t;
      s.phase = "excite";
      s.position_m = &position;
      s.velocity_m_s = &velocity;
      s.radius_m = &radius;
      s.contact_count = &contacts;
      writer.write(s);
    }
    EXPECT_EQ(writer.count(), 2u);
  }  // the destructor writes the collection
  const std::string first = read_text(dir / "snapshot_000000.vtp");
  EXPECT_NE(first.find("<VTKFile type=\"PolyData\""), std::string::npos);
  EXPECT_NE(first.find("NumberOfPoints=\"2\""), std::string::npos);
  for (const char* name : {"Name=\"velocity_m_s\" NumberOfComponents=\"3\"", "Name=\"radius_m\"",
                           "Name=\"contact_count\"", "Name=\"connectivity\"", "Name=\"offsets\""}) {
    EXPECT_NE(first.find(name), std::string::npos) << name;
  }
  EXPECT_NE(first.find("0.003 0 0"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "snapshot_000001.vtp"));
  const std::string collection = read_text(dir / "snapshots.pvd");
  EXPECT_NE(collection.find("timestep=\"0\" group=\"\" part=\"0\" file=\"snapshot_000000.vtp\""),
            std::string::npos)
      << collection;
  EXPECT_NE(collection.find("timestep=\"1e-04\""), std::string::npos) << collection;
  fs::remove_all(dir);
}

TEST(Vtk, MismatchedArraysAreRefused) {
  const fs::path dir = fs::temp_directory_path() / "granudamp_vtk_mismatch_test";
  const std::vector<Vec3> position = {Vec3::Zero(), Vec3::Zero()};
  const std::vector<double> radius = {0.001};
  SnapshotWriter writer(dir);
  Snapshot s;
  s.position_m = &position;
  s.radius_m = &radius;
  EXPECT_THROW(writer.write(s), Error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace granudamp::io
