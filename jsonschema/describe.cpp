#include "jsonschema/describe.hpp"

#include <optional>
#include <string_view>
#include <utility>
#include <vector>

namespace granudamp::jsonschema {
namespace {

using nlohmann::json;

// engine/error.hpp's join_words, which this library (below the engine) cannot include.
std::string join(const std::vector<std::string>& words, std::string_view separator) {
  std::string out;
  for (const std::string& w : words) {
    if (!out.empty()) out += separator;
    out += w;
  }
  return out;
}

std::string number_range(const json& schema, std::string kind) {
  const auto bound = [&](const char* inclusive,
                         const char* exclusive) -> std::optional<std::pair<bool, json>> {
    if (auto it = schema.find(inclusive); it != schema.end()) return std::pair{true, *it};
    if (auto it = schema.find(exclusive); it != schema.end()) return std::pair{false, *it};
    return std::nullopt;
  };
  const auto lower = bound("minimum", "exclusiveMinimum");
  const auto upper = bound("maximum", "exclusiveMaximum");
  if (lower && upper) {
    return kind + " in " + (lower->first ? "[" : "(") + lower->second.dump() + ", " +
           upper->second.dump() + (upper->first ? "]" : ")");
  }
  if (lower) return kind + (lower->first ? " >= " : " > ") + lower->second.dump();
  if (upper) return kind + (upper->first ? " <= " : " < ") + upper->second.dump();
  return kind;
}

}  // namespace

// The "type" keyword when it names one type; "" otherwise.
std::string type_of(const json& schema) {
  const auto type = schema.is_object() ? schema.find("type") : schema.end();
  return schema.is_object() && type != schema.end() && type->is_string() ? type->get<std::string>()
                                                                         : "";
}

const json& resolve_ref(const json& schema, const json& root) {
  const auto ref = schema.find("$ref");
  if (ref == schema.end()) return schema;
  const std::string target = ref->get<std::string>();
  return resolve_ref(root.at(json::json_pointer(target.substr(1))), root);
}

std::string describe(const json& schema_or_ref, const json& root) {
  const json& schema = resolve_ref(schema_or_ref, root);
  if (schema.is_boolean()) return schema.get<bool>() ? "any value" : "nothing (not allowed)";
  if (auto it = schema.find("const"); it != schema.end()) return it->dump();
  if (auto it = schema.find("enum"); it != schema.end()) {
    std::vector<std::string> values;
    for (const json& v : *it) values.push_back(v.dump());
    return "one of " + join(values, ", ");
  }
  for (const char* alternatives : {"oneOf", "anyOf"}) {
    if (auto it = schema.find(alternatives); it != schema.end() && !schema.contains("type")) {
      std::vector<std::string> each;
      for (const json& alternative : *it) each.push_back(describe(alternative, root));
      return join(each, " or ");
    }
  }
  const std::string type = type_of(schema);
  if (type == "number" || type == "integer") return number_range(schema, type);
  if (type == "boolean") return "true or false";
  if (type == "string") return "a string";
  if (type == "array") {
    std::string count;
    if (schema.contains("minItems") &&
        schema.value("minItems", 0) == schema.value("maxItems", -1)) {
      count = schema["minItems"].dump() + " ";
    }
    const auto items = schema.find("items");
    return "an array of " + count + "items" +
           (items == schema.end() ? "" : " (" + describe(*items, root) + ")");
  }
  if (type == "object") {
    std::vector<std::string> names;
    const json properties = schema.value("properties", json::object());
    for (const auto& [name, _] : properties.items()) names.push_back(name);
    if (!names.empty()) {
      std::vector<std::string> required;
      for (const json& name : schema.value("required", json::array())) required.push_back(name);
      return "an object with fields " + join(names, ", ") +
             (required.empty() ? "" : " (required: " + join(required, ", ") + ")");
    }
    if (auto it = schema.find("additionalProperties"); it != schema.end() && it->is_object()) {
      return "an object of named entries, each " + describe(*it, root);
    }
    return "an object";
  }
  return "any value";
}

}  // namespace granudamp::jsonschema
