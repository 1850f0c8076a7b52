#pragma once
// The scene schema (schemas/scene.schema.json in schema_dir()), loaded once per
// directory, and what each location of a scene accepts in words (with its unit, read from
// the field name's suffix). Internal to engine/io: the scene loader and its overrides.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "jsonschema/validator.hpp"

namespace granudamp::io {

class SceneSchema {
 public:
  explicit SceneSchema(nlohmann::json root);

  const nlohmann::json& root() const { return root_; }
  // The kind's validator: the same definitions, rooted at "#/definitions/<kind>", so that
  // subschema_at finds the fields of that kind.
  const jsonschema::Validator& validator(std::string_view kind) const {
    return kind == "damper" ? damper_ : particles_;
  }
  // What `pointer` of a `kind` scene accepts, with its unit; for a location the schema
  // does not have, what its nearest ancestor that the schema has accepts.
  std::string accepted_at(std::string_view kind, const std::string& pointer) const;

 private:
  jsonschema::Validator for_kind(const std::string& kind) const;

  nlohmann::json root_;
  jsonschema::Validator damper_, particles_;
};

// The schema of schema_dir(), loaded on first use; an Error if it cannot be read.
const SceneSchema& scene_schema();

// The unescaped tokens of `pointer`, outermost first; an Error (refused, at `pointer`)
// when it is not a JSON pointer.
std::vector<std::string> pointer_tokens(const std::string& pointer);
// A token that is all digits: an array index as --set writes it (particles.0.diameter_m).
bool is_index(std::string_view token);
// `word` as a JSON string, quoted and escaped, for messages.
std::string json_string(std::string_view word);

}  // namespace granudamp::io
