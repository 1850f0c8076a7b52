#include "engine/io/scene_schema.hpp"

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <utility>

#include "engine/error.hpp"
#include "engine/io/files.hpp"
#include "engine/io/json_text.hpp"
#include "jsonschema/describe.hpp"
#include "jsonschema/pointer.hpp"

namespace granudamp::io {
namespace {

using jsonschema::describe;
using jsonschema::resolve_ref;
using jsonschema::type_of;
using jsonschema::Validator;
using nlohmann::json;

// Units by the field-name suffix that names them (names carry units). Where one
// suffix ends another, the longer comes first.
struct SuffixUnit {
  std::string_view suffix, unit;
};
constexpr SuffixUnit kUnits[] = {
    {"_Ns_per_m", "N s/m"}, {"_N_per_m", "N/m"}, {"_kg_m3", "kg/m^3"}, {"_m_s2", "m/s^2"},
    {"_rad_s", "rad/s"},    {"_m_s", "m/s"},     {"_Hz", "Hz"},        {"_Pa", "Pa"},
    {"_kg", "kg"},          {"_J", "J"},         {"_s", "s"},          {"_m", "m"},
};

// The unit of the value at `pointer`: that of the innermost field name (array indices
// skipped, so /particles/0/position_m/2 is in m); "" when dimensionless or not a number.
std::string_view unit_at(const std::string& pointer) {
  std::vector<std::string> tokens = pointer_tokens(pointer);
  for (auto it = tokens.rbegin(); it != tokens.rend(); ++it) {
    if (is_index(*it)) continue;
    for (const SuffixUnit& u : kUnits) {
      if (std::string_view(*it).ends_with(u.suffix)) return u.unit;
    }
    return "";
  }
  return "";
}

}  // namespace

std::vector<std::string> pointer_tokens(const std::string& pointer) {
  std::optional<std::vector<std::string>> tokens = jsonschema::split_pointer(pointer);
  if (!tokens) {
    throw Error(ErrorKind::refused, pointer, "is not a JSON pointer",
                "\"/section/field\", ~0 for '~', ~1 for '/'");
  }
  return std::move(*tokens);
}

bool is_index(std::string_view token) {
  return !token.empty() &&
         std::all_of(token.begin(), token.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::string json_string(std::string_view word) {
  return echoed_json(json(std::string(word)));
}

SceneSchema::SceneSchema(json root)
    : root_(std::move(root)), damper_(for_kind("damper")), particles_(for_kind("particles")) {}

std::string SceneSchema::accepted_at(std::string_view kind, const std::string& pointer) const {
  const Validator& v = validator(kind);
  const auto with_unit = [&](std::string what, const std::string& at) {
    const std::string_view unit = unit_at(at);
    return unit.empty() ? what : what + ", " + std::string(unit);
  };
  if (const json* schema = v.subschema_at(pointer)) {
    return with_unit(describe(*schema, root_), pointer);
  }
  // The deepest ancestor the schema defines, found from the top down: the schema is a few
  // levels deep, so this is linear in the pointer's length (walking up from the pointer's
  // end was quadratic: a path of 32,000 parts took 3 s).
  std::string ancestor;
  const json* schema = v.subschema_at(ancestor);
  for (const std::string& token : pointer_tokens(pointer)) {
    const std::string child = jsonschema::child_pointer(ancestor, token);
    const json* inner = v.subschema_at(child);
    if (inner == nullptr) break;
    ancestor = child;
    schema = inner;
  }
  if (schema == nullptr) return "a field the schema defines";
  const std::string where = ancestor.empty() ? "the top level" : ancestor;
  const json& resolved = resolve_ref(*schema, root_);
  if (type_of(resolved) == "object" && resolved.contains("properties")) {
    std::vector<std::string> names;
    for (const auto& [name, _] : resolved["properties"].items()) names.push_back(name);
    return "a field of " + where + ": " + join_words(names, ", ");
  }
  return with_unit("nothing inside " + where + ", which is " + describe(resolved, root_), ancestor);
}

Validator SceneSchema::for_kind(const std::string& kind) const {
  return Validator(
      json{{"$ref", "#/definitions/" + kind}, {"definitions", root_.at("definitions")}});
}

const SceneSchema& scene_schema() {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<const SceneSchema>> loaded;
  const std::string dir = schema_dir();
  const std::lock_guard lock(mutex);
  auto& schema = loaded[dir];
  if (!schema) {
    const std::filesystem::path file = std::filesystem::path(dir) / "scene.schema.json";
    try {
      schema = std::make_unique<const SceneSchema>(
          read_json(read_text(file, "scene schema"), file.string()));
    } catch (const std::exception& e) {
      throw unusable_schema(file, "scene", e);
    }
  }
  return *schema;
}

}  // namespace granudamp::io
