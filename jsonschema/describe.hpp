#pragma once
// A schema in words, for error messages: what a location accepts ("number in (0, 1]",
// "one of \"allow\", \"clip\"", "an object with fields ...").
#include <nlohmann/json.hpp>
#include <string>

namespace granudamp::jsonschema {

// `schema_or_ref` (a subschema of `root`, local $refs followed) in words.
std::string describe(const nlohmann::json& schema_or_ref, const nlohmann::json& root);
// The subschema a local "$ref" ("#/definitions/...") names, followed to the end; the
// schema itself when it has no $ref.
const nlohmann::json& resolve_ref(const nlohmann::json& schema, const nlohmann::json& root);
// The "type" keyword when it names one type; "" otherwise.
std::string type_of(const nlohmann::json& schema);

}  // namespace granudamp::jsonschema
