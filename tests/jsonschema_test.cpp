// Specification of granudamp::jsonschema::Validator: the official
// JSON-Schema-Test-Suite (draft-07) for every keyword it implements, then the
// messages, pointers and subschema lookups granudamp's users see.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "jsonschema/validator.hpp"

namespace granudamp::jsonschema {
namespace {

using nlohmann::json;

// ---------------------------------------------------------------------------
// The official suite

json load_suite_file(const std::string& name) {
  const std::string path =
      std::string(JSON_SCHEMA_TEST_SUITE_DIR) + "/tests/draft7/" + name + ".json";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  return json::parse(in);
}

// Suite groups whose schema the constructor must reject. Their cases are not
// evaluated; the test asserts the rejection instead, so a group that starts to
// construct (or vanishes from the suite) fails loudly.
struct RejectedGroup {
  std::string_view file;
  std::string_view group;
  std::string_view reason;
};

constexpr RejectedGroup kRejectedGroups[] = {
    {"definitions", "valid definition",
     "$ref to the remote draft-07 meta-schema (http://json-schema.org/draft-07/schema#)"},
    {"definitions", "invalid definition",
     "$ref to the remote draft-07 meta-schema (http://json-schema.org/draft-07/schema#)"},
    {"ref", "escaped pointer ref",
     "its $ref targets are non-keyword members of the root (\"tilda~field\"), which the "
     "constructor rejects as unknown keywords; RefDecodesTildeSlashAndPercentEscapes runs the "
     "same cases with the targets under definitions"},
    {"ref", "remote ref, containing refs itself", "remote $ref to the draft-07 meta-schema"},
    {"ref", "Recursive references between schemas",
     "$id-based resolution (\"$ref\": \"node\" relative to \"$id\")"},
    {"refRemote", "remote ref", "remote $ref"},
    {"refRemote", "fragment within remote ref", "remote $ref"},
    {"refRemote", "ref within remote ref", "remote $ref"},
    {"refRemote", "base URI change", "$id base URI change and remote $ref"},
    {"refRemote", "base URI change - change folder", "$id base URI change and remote $ref"},
    {"refRemote", "base URI change - change folder in subschema",
     "$id base URI change and remote $ref"},
    {"refRemote", "root ref in remote ref", "remote $ref"},
};

const RejectedGroup* rejection(std::string_view file, std::string_view group) {
  for (const RejectedGroup& rejected : kRejectedGroups) {
    if (rejected.file == file && rejected.group == group) return &rejected;
  }
  return nullptr;
}

std::string describe(const std::vector<Violation>& violations) {
  std::string text;
  for (const Violation& violation : violations) {
    text += "\n  \"" + violation.pointer + "\": " + violation.message;
  }
  return text.empty() ? " none" : text;
}

// Every violation has a message and points into the instance: at a value it
// has, or (for a missing member) at a member of an object it has.
void expect_well_formed(const std::vector<Violation>& violations, const json& instance) {
  for (const Violation& violation : violations) {
    EXPECT_FALSE(violation.message.empty()) << "at \"" << violation.pointer << "\"";
    if (violation.pointer.empty()) continue;
    const json::json_pointer pointer(violation.pointer);
    EXPECT_TRUE(instance.contains(pointer) || (instance.contains(pointer.parent_pointer()) &&
                                               instance[pointer.parent_pointer()].is_object()))
        << "\"" << violation.pointer << "\" is not a location of " << instance.dump();
  }
}

class Draft7Suite : public ::testing::TestWithParam<const char*> {};

TEST_P(Draft7Suite, EveryCaseGetsTheSuitesVerdict) {
  const std::string file = GetParam();
  const json groups = load_suite_file(file);
  ASSERT_TRUE(groups.is_array());
  ASSERT_FALSE(groups.empty());
  int evaluated = 0;
  int rejected_cases = 0;
  for (const json& group : groups) {
    const std::string description = group.at("description").get<std::string>();
    SCOPED_TRACE(file + ": " + description);
    const json& cases = group.at("tests");
    if (const RejectedGroup* rejected = rejection(file, description)) {
      EXPECT_THROW(Validator{group.at("schema")}, granudamp::Error) << rejected->reason;
      rejected_cases += static_cast<int>(cases.size());
      continue;
    }
    std::optional<Validator> validator;
    try {
      validator.emplace(group.at("schema"));
    } catch (const std::exception& error) {
      ADD_FAILURE() << "schema rejected: " << error.what();
      continue;
    }
    for (const json& test : cases) {
      const json& instance = test.at("data");
      const std::vector<Violation> violations = validator->validate(instance);
      EXPECT_EQ(violations.empty(), test.at("valid").get<bool>())
          << test.at("description").get<std::string>() << "\n instance: " << instance.dump()
          << "\n violations:" << describe(violations);
      expect_well_formed(violations, instance);
      ++evaluated;
    }
  }
  EXPECT_GT(evaluated + rejected_cases, 0);
  std::cout << "[ suite    ] draft7/" << file << ".json: " << evaluated << " cases evaluated, "
            << rejected_cases << " in rejected groups\n";
}

INSTANTIATE_TEST_SUITE_P(JsonSchemaTestSuite, Draft7Suite,
                         ::testing::Values("additionalItems", "additionalProperties", "allOf",
                                           "anyOf", "boolean_schema", "const", "contains",
                                           "default", "definitions", "dependencies", "enum",
                                           "exclusiveMaximum", "exclusiveMinimum", "if-then-else",
                                           "items", "maxItems", "maxLength", "maxProperties",
                                           "maximum", "minItems", "minLength", "minProperties",
                                           "minimum", "multipleOf", "not", "oneOf", "pattern",
                                           "patternProperties", "properties", "propertyNames",
                                           "ref", "refRemote", "required", "type", "uniqueItems"),
                         [](const ::testing::TestParamInfo<const char*>& param) {
                           std::string name = param.param;
                           for (char& c : name) {
                             if (c == '-') c = '_';
                           }
                           return name;
                         });

TEST(Draft7SuiteRejections, NameGroupsThatExistInTheSuite) {
  for (const RejectedGroup& rejected : kRejectedGroups) {
    const json groups = load_suite_file(std::string(rejected.file));
    const bool found = std::any_of(groups.begin(), groups.end(), [&](const json& group) {
      return group.at("description").get<std::string>() == rejected.group;
    });
    EXPECT_TRUE(found) << rejected.file << ": \"" << rejected.group << "\"";
  }
}

// The suite's "escaped pointer ref" cases, with the targets moved under
// definitions so that the schema has no unknown keywords.
TEST(Ref, DecodesTildeSlashAndPercentEscapes) {
  const Validator validator(json::parse(R"({
    "definitions": {
      "tilda~field": {"type": "integer"},
      "slash/field": {"type": "integer"},
      "percent%field": {"type": "integer"}
    },
    "properties": {
      "tilda": {"$ref": "#/definitions/tilda~0field"},
      "slash": {"$ref": "#/definitions/slash~1field"},
      "percent": {"$ref": "#/definitions/percent%25field"}
    }
  })"));
  for (const char* field : {"tilda", "slash", "percent"}) {
    SCOPED_TRACE(field);
    EXPECT_TRUE(validator.validate(json{{field, 123}}).empty());
    const auto violations = validator.validate(json{{field, "aoeu"}});
    ASSERT_EQ(violations.size(), 1u) << describe(violations);
    EXPECT_EQ(violations[0].pointer, std::string("/") + field);
  }
}

// ---------------------------------------------------------------------------
// Messages and pointers

std::vector<Violation> violations_of(const char* schema, const char* instance) {
  return Validator(json::parse(schema)).validate(json::parse(instance));
}

// The message of the one violation expected, or a description of what came instead.
std::string only_message(const char* schema, const char* instance) {
  const auto violations = violations_of(schema, instance);
  if (violations.size() != 1)
    return std::to_string(violations.size()) + " violations:" + describe(violations);
  return violations[0].message;
}

TEST(Messages, MaximumNamesTheBoundAndPointsAtTheValue) {
  const auto violations = violations_of(
      R"({"properties": {"granules": {"properties": {"mass_kg": {"type": "number", "maximum": 2.9}}}}})",
      R"({"granules": {"mass_kg": 3.5}})");
  ASSERT_EQ(violations.size(), 1u) << describe(violations);
  EXPECT_EQ(violations[0].pointer, "/granules/mass_kg");
  EXPECT_EQ(violations[0].message, "3.5 is above the maximum 2.9");
}

TEST(Messages, NumericBoundsSayWhichSideIsWrong) {
  const char* schema = R"({"minimum": 1, "exclusiveMaximum": 10, "multipleOf": 0.5})";
  EXPECT_EQ(only_message(schema, "0.5"), "0.5 is below the minimum 1");
  EXPECT_EQ(only_message(schema, "10"), "10 is not below the exclusive maximum 10");
  EXPECT_EQ(only_message(schema, "1.2"), "1.2 is not a multiple of 0.5");
  EXPECT_EQ(only_message(R"({"exclusiveMinimum": 0})", "0"),
            "0 is not above the exclusive minimum 0");
  EXPECT_TRUE(violations_of(schema, "9.5").empty());
}

TEST(Messages, IntegerBoundsCompareExactlyAcrossSignedAndUnsigned) {
  // nlohmann parses 10^19 as uint64 and -1 as int64; neither fits the other's type.
  EXPECT_EQ(only_message(R"({"minimum": 10000000000000000000})", "-1"),
            "-1 is below the minimum 10000000000000000000");
  EXPECT_EQ(only_message(R"({"maximum": 9223372036854775807})", "18446744073709551615"),
            "18446744073709551615 is above the maximum 9223372036854775807");
  EXPECT_TRUE(violations_of(R"({"maximum": -1})", "-9223372036854775808").empty());
  // 18446744073709551615 = 3 * 6148914691236517205, beyond a double's exact integers.
  EXPECT_TRUE(violations_of(R"({"multipleOf": 3})", "18446744073709551615").empty());
  EXPECT_EQ(only_message(R"({"multipleOf": 2})", "-9223372036854775807"),
            "-9223372036854775807 is not a multiple of 2");
}

TEST(Messages, WrongTypeNamesExpectedAndActualType) {
  const auto violations = violations_of(R"({"type": "number"})", R"("3.5")");
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_EQ(violations[0].pointer, "");
  EXPECT_EQ(violations[0].message, "expected a number, got a string");
  EXPECT_EQ(only_message(R"({"type": ["integer", "null"]})", "true"),
            "expected an integer or null, got a boolean");
}

TEST(Messages, IntegerIsANumberWithZeroFractionalPart) {
  const char* schema = R"({"type": "integer"})";
  EXPECT_TRUE(violations_of(schema, "1.0").empty());
  EXPECT_TRUE(violations_of(schema, "-3").empty());
  const auto violations = violations_of(schema, "1.5");
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_EQ(violations[0].message, "expected an integer, got 1.5");
}

TEST(Messages, EnumListsTheAcceptedValues) {
  const auto violations = violations_of(
      R"({"properties": {"overlap": {"enum": ["allow", "clip"]}}})", R"({"overlap": "foo"})");
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_EQ(violations[0].pointer, "/overlap");
  EXPECT_EQ(violations[0].message, R"("foo" is not one of ["allow","clip"])");
}

TEST(Messages, UnknownFieldListsTheDeclaredFields) {
  const auto violations =
      violations_of(R"({"properties": {"a": {}, "b": {}, "c": {}}, "additionalProperties": false})",
                    R"({"a": 1, "foo": 2})");
  ASSERT_EQ(violations.size(), 1u) << describe(violations);
  EXPECT_EQ(violations[0].pointer, "/foo");
  EXPECT_EQ(violations[0].message, R"(unknown field "foo")");
  EXPECT_EQ(violations[0].accepted, "a, b, c");
}

TEST(Messages, AClosedObjectWithNoFieldsSaysSoAndAcceptsNothing) {
  const auto violations = violations_of(R"({"additionalProperties": false})", R"({"foo": 2})");
  ASSERT_EQ(violations.size(), 1u) << describe(violations);
  EXPECT_EQ(violations[0].message, R"(unknown field "foo" (this object accepts no fields))");
  EXPECT_EQ(violations[0].accepted, "");
}

TEST(Messages, MissingRequiredFieldPointsAtTheMissingMember) {
  const auto violations =
      violations_of(R"({"properties": {"granules": {"required": ["mass_kg", "diameter_m"]}}})",
                    R"({"granules": {"mass_kg": 1.45}})");
  ASSERT_EQ(violations.size(), 1u) << describe(violations);
  EXPECT_EQ(violations[0].pointer, "/granules/diameter_m");
  EXPECT_EQ(violations[0].message, R"(missing required field "diameter_m")");
}

TEST(Messages, PointerTokensAreEscaped) {
  const auto violations =
      violations_of(R"({"additionalProperties": {"type": "string"}})", R"({"a/b~c": 1})");
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_EQ(violations[0].pointer, "/a~1b~0c");
}

TEST(Messages, ArrayItemsArePointedAtByIndex) {
  const auto violations =
      violations_of(R"({"items": {"type": "number"}, "uniqueItems": true})", R"([1, "x", 1])");
  ASSERT_EQ(violations.size(), 2u) << describe(violations);
  EXPECT_EQ(violations[0].pointer, "/1");
  EXPECT_EQ(violations[0].message, "expected a number, got a string");
  EXPECT_EQ(violations[1].pointer, "/2");
  EXPECT_EQ(violations[1].message, "item 2 repeats item 0 (items must be unique)");
}

TEST(Messages, LengthsCountCodePointsNotBytes) {
  // "日本語" is 3 code points, 9 bytes of UTF-8.
  EXPECT_TRUE(violations_of(R"({"maxLength": 3, "pattern": "^.{3}$"})", R"("日本語")").empty());
  const auto violations = violations_of(R"({"minLength": 4})", R"("日本語")");
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_EQ(violations[0].message, R"("日本語" has 3 characters, expected at least 4 characters)");
}

TEST(Messages, AnyOfReportsTheAlternativeThatGotFurthest) {
  // The object alternative fits the instance's shape; its complaint is the useful one.
  const auto violations = violations_of(
      R"({"anyOf": [{"type": "number"},
                    {"type": "object", "properties": {"x": {"type": "string"}}}]})",
      R"({"x": 1})");
  ASSERT_EQ(violations.size(), 1u) << describe(violations);
  EXPECT_EQ(violations[0].pointer, "/x");
  EXPECT_EQ(violations[0].message, "expected a string, got a number");
}

TEST(Messages, AnyOfSummarisesAlternativesThatFailEquallyEarly) {
  const auto violations = violations_of(
      R"({"anyOf": [{"type": "number"}, {"type": "object", "required": ["x"]}]})", "true");
  ASSERT_EQ(violations.size(), 1u) << describe(violations);
  EXPECT_EQ(violations[0].pointer, "");
  EXPECT_EQ(violations[0].message,
            "matches none of the 2 accepted alternatives: (1) expected a number, got a boolean; "
            "(2) expected an object, got a boolean");
}

TEST(Messages, OneOfNamesTheAlternativesThatBothMatched) {
  EXPECT_EQ(
      only_message(R"({"oneOf": [{"type": "integer"}, {"minimum": 2}, {"type": "string"}]})", "3"),
      R"(matches alternatives 1 ({"type":"integer"}) and 2 ({"minimum":2}) of 3, )"
      "but must match exactly one");
  // A titled alternative is named by its title, also through $ref.
  EXPECT_EQ(
      only_message(R"({"definitions": {"hertz": {"title": "Hertz contact", "required": ["E_Pa"]}},
                             "oneOf": [{"$ref": "#/definitions/hertz"}, {"required": ["k_N_per_m"]}]})",
                   R"({"E_Pa": 1e9, "k_N_per_m": 1e5})"),
      R"(matches alternatives 1 (Hertz contact) and 2 ({"required":["k_N_per_m"]}) of 2, )"
      "but must match exactly one");
}

TEST(Messages, AdditionalItemsFalseSaysHowManyAreAccepted) {
  const auto violations = violations_of(
      R"({"items": [{"type": "number"}, {"type": "number"}], "additionalItems": false})",
      "[1, 2, 3, 4]");
  ASSERT_EQ(violations.size(), 1u) << describe(violations);
  EXPECT_EQ(violations[0].pointer, "/2");
  EXPECT_EQ(violations[0].message, "unexpected item 2 (at most 2 items accepted)");
}

TEST(Messages, DependencyNamesItsTrigger) {
  const auto violations = violations_of(
      R"({"dependencies": {"restitution": ["impact_speed_m_per_s"]}})", R"({"restitution": 0.8})");
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_EQ(violations[0].pointer, "/impact_speed_m_per_s");
  EXPECT_EQ(
      violations[0].message,
      R"(missing required field "impact_speed_m_per_s" (because field "restitution" is present))");
}

TEST(Messages, AllOfBranchesDoNotRepeatTheSameViolation) {
  const auto violations =
      violations_of(R"({"allOf": [{"required": ["a"]}, {"required": ["a"]}]})", "{}");
  EXPECT_EQ(violations.size(), 1u) << describe(violations);
}

// ---------------------------------------------------------------------------
// Schemas the constructor refuses

// The Error (kind failed: a schema is the installation's) refusing `schema`, whose
// message has `message_part`; its pointer is where in the schema.
std::string expect_rejected(const char* schema, const std::string& message_part) {
  try {
    Validator{json::parse(schema)};
    ADD_FAILURE() << "accepted " << schema;
  } catch (const granudamp::Error& error) {
    EXPECT_EQ(error.kind(), granudamp::ErrorKind::failed);
    EXPECT_NE(error.message().find(message_part), std::string::npos) << error.what();
    return error.pointer();
  }
  return "(accepted)";
}

TEST(Constructor, RejectsUnknownKeywordsNamingWhere) {
  EXPECT_EQ(expect_rejected(R"({"properties": {"mass_kg": {"maximun": 3}}})",
                            R"(unknown keyword "maximun")"),
            "/properties/mass_kg");
  EXPECT_EQ(expect_rejected(R"({"$defs": {}})", R"(unknown keyword "$defs")"), "");
}

TEST(Constructor, IgnoresAnnotationsAndExtensions) {
  const Validator validator(json::parse(R"({
    "$schema": "http://json-schema.org/draft-07/schema#", "$id": "https://example.org/scene",
    "$comment": "c", "title": "t", "description": "d", "default": 1, "examples": [1],
    "format": "uri", "x-unit": "kg", "type": "integer"})"));
  EXPECT_TRUE(validator.validate(2).empty());
  EXPECT_FALSE(validator.validate("2").empty());
}

TEST(Constructor, RejectsReferencesItCannotResolveLocally) {
  expect_rejected(R"({"$ref": "http://example.org/scene.json"})", "is not local");
  expect_rejected(R"({"$ref": "other.json#/definitions/a"})", "is not local");
  expect_rejected(R"({"$ref": "#/definitions/missing", "definitions": {}})", "names nothing");
  expect_rejected(R"({"$ref": "#anchor"})", "is not a JSON pointer fragment");
}

TEST(Constructor, RejectsReferenceCyclesThatNeverReachAValue) {
  expect_rejected(R"({"allOf": [{"$ref": "#"}]})", "would not end");
  expect_rejected(R"({"dependencies": {"a": {"$ref": "#"}}})", "would not end");
  expect_rejected(
      R"({"definitions": {"a": {"$ref": "#/definitions/b"}, "b": {"not": {"$ref": "#/definitions/a"}}},
                      "$ref": "#/definitions/a"})",
      "would not end");
  // Recursion through properties consumes the instance, so it ends.
  EXPECT_NO_THROW(Validator{json::parse(R"({"properties": {"child": {"$ref": "#"}}})")});
}

TEST(Constructor, RejectsMalformedKeywordValues) {
  expect_rejected(R"({"type": "float"})", R"("float" is not a type)");
  expect_rejected(R"({"minLength": -1})", "non-negative integer");
  expect_rejected(R"({"multipleOf": 0})", "above 0");
  expect_rejected(R"({"exclusiveMaximum": true})", "not draft-04's boolean");
  expect_rejected(R"({"pattern": "(unclosed"})", "not an ECMAScript regular expression");
  expect_rejected(R"({"required": "a"})", "array of field names");
  expect_rejected(R"({"properties": {"a": 3}})", "must be an object or a boolean");
}

// ---------------------------------------------------------------------------
// subschema_at

const char* const kSceneSchema = R"({
  "definitions": {
    "mass": {"type": "number", "exclusiveMinimum": 0, "maximum": 10},
    "granule": {"properties": {"mass_kg": {"$ref": "#/definitions/mass"}}}
  },
  "type": "object",
  "properties": {
    "granules": {"allOf": [{"$ref": "#/definitions/granule"}, {"required": ["mass_kg"]}]},
    "walls": {"type": "array", "items": {"properties": {"name": {"type": "string"}}}},
    "tags": {"additionalProperties": {"type": "string"}},
    "stages": {"items": [{"const": "settle"}, {"const": "shake"}]},
    "retired": false
  },
  "patternProperties": {"^x_": {"type": "boolean"}},
  "additionalProperties": false
})";

TEST(SubschemaAt, FollowsPropertiesRefAndAllOf) {
  const json schema = json::parse(kSceneSchema);
  const Validator validator(schema);
  const json* mass = validator.subschema_at("/granules/mass_kg");
  ASSERT_NE(mass, nullptr);
  EXPECT_EQ(*mass, schema["definitions"]["mass"]);
}

TEST(SubschemaAt, FollowsItemsAdditionalPropertiesAndPatternProperties) {
  const Validator validator(json::parse(kSceneSchema));
  const json* name = validator.subschema_at("/walls/3/name");
  ASSERT_NE(name, nullptr);
  EXPECT_EQ(*name, json::parse(R"({"type": "string"})"));
  const json* tag = validator.subschema_at("/tags/anything");
  ASSERT_NE(tag, nullptr);
  EXPECT_EQ(*tag, json::parse(R"({"type": "string"})"));
  const json* stage = validator.subschema_at("/stages/1");
  ASSERT_NE(stage, nullptr);
  EXPECT_EQ(*stage, json::parse(R"({"const": "shake"})"));
  const json* flag = validator.subschema_at("/x_debug");
  ASSERT_NE(flag, nullptr);
  EXPECT_EQ(*flag, json::parse(R"({"type": "boolean"})"));
}

TEST(SubschemaAt, RootIsTheWholeSchema) {
  const json schema = json::parse(kSceneSchema);
  const Validator validator(schema);
  ASSERT_NE(validator.subschema_at(""), nullptr);
  EXPECT_EQ(*validator.subschema_at(""), schema);
}

TEST(SubschemaAt, UnknownLocationsAreNull) {
  const Validator validator(json::parse(kSceneSchema));
  EXPECT_EQ(validator.subschema_at("/granules/volume_m3"), nullptr);  // declared nowhere
  EXPECT_EQ(validator.subschema_at("/nope"), nullptr);                // additionalProperties: false
  EXPECT_EQ(validator.subschema_at("/stages/2"), nullptr);            // past positional items
  EXPECT_EQ(validator.subschema_at("/walls/first"), nullptr);         // not an array index
  EXPECT_EQ(validator.subschema_at("/walls/01"), nullptr);            // not an array index
  EXPECT_EQ(validator.subschema_at("/retired"), nullptr);             // schema false admits nothing
  EXPECT_EQ(validator.subschema_at("granules/mass_kg"), nullptr);     // not a JSON pointer
}

}  // namespace
}  // namespace granudamp::jsonschema
