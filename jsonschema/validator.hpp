#pragma once
// A JSON Schema (draft-07 subset) validator: the keywords granudamp's own schemas
// use, tested against the official JSON-Schema-Test-Suite for those keywords. Written here
// because no Debian package offers a C++ validator for nlohmann::json.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/error.hpp"

namespace granudamp::jsonschema {

struct Violation {
  std::string pointer;  // JSON pointer into the instance, "" for the root
  std::string message;  // what is wrong
  std::string accepted;  // what would be accepted there, where the schema lists it
                         // (the fields of a closed object); "" otherwise
};

class Validator {
 public:
  // Throws granudamp::Error (engine/error.hpp), kind failed, at the schema's location
  // ("/properties/mass_kg": its pointer) saying what is wrong there, if the schema uses a
  // keyword this validator lacks or one it cannot evaluate as draft-07 prescribes.
  explicit Validator(nlohmann::json schema);
  // Empty when the instance is valid.
  std::vector<Violation> validate(const nlohmann::json& instance) const;
  // The subschema that governs the value at `pointer` of an instance (following
  // properties, additionalProperties, items, $ref, allOf); nullptr if the schema admits no such location.
  const nlohmann::json* subschema_at(const std::string& pointer) const;

 private:
  nlohmann::json schema_;
};

}  // namespace granudamp::jsonschema
