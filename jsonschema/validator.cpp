#include "jsonschema/validator.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
// GCC 12-14 report a false -Wmaybe-uninitialized inside <regex> when
// optimising with -fsanitize (https://gcc.gnu.org/bugzilla/show_bug.cgi?id=105616),
// which -Werror would turn into a failed GRANUDAMP_SANITIZE build.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <regex>
#pragma GCC diagnostic pop
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "jsonschema/pointer.hpp"

namespace granudamp::jsonschema {
namespace {

using nlohmann::json;

// ---------------------------------------------------------------------------
// Local references (the pointer helpers are jsonschema/pointer.hpp)

int hex_digit_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// A URI fragment with its %XX escapes decoded; nullopt for a malformed escape.
std::optional<std::string> percent_decode(std::string_view text) {
  std::string decoded;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      decoded += text[i];
      continue;
    }
    if (i + 2 >= text.size()) return std::nullopt;
    const int high = hex_digit_value(text[i + 1]);
    const int low = hex_digit_value(text[i + 2]);
    if (high < 0 || low < 0) return std::nullopt;
    decoded += static_cast<char>(high * 16 + low);
    i += 2;
  }
  return decoded;
}

// The JSON pointer a local reference ("#", "#/definitions/x", "#/a%25b") spells;
// nullopt if `ref` is not a fragment holding a pointer.
std::optional<std::string> ref_pointer(std::string_view ref) {
  if (ref.empty() || ref.front() != '#') return std::nullopt;
  auto pointer = percent_decode(ref.substr(1));
  if (!pointer || !split_pointer(*pointer)) return std::nullopt;
  return pointer;
}

// The value a local reference names inside `root`; nullptr if it names nothing.
const json* resolve_local_ref(const json& root, std::string_view ref) {
  const auto pointer = ref_pointer(ref);
  if (!pointer) return nullptr;
  const auto tokens = split_pointer(*pointer);
  const json* node = &root;
  for (const std::string& token : *tokens) {
    if (node->is_object()) {
      const auto member = node->find(token);
      if (member == node->end()) return nullptr;
      node = &*member;
    } else if (node->is_array()) {
      const auto index = array_index(token);
      if (!index || *index >= node->size()) return nullptr;
      node = &(*node)[*index];
    } else {
      return nullptr;
    }
  }
  return node;
}

// `schema` with any $ref followed to the schema it names. The constructor has
// ruled out dangling references and reference cycles, so this terminates.
const json& dereferenced(const json& root, const json& schema) {
  const json* current = &schema;
  while (current->is_object()) {
    const auto ref = current->find("$ref");
    if (ref == current->end()) break;
    current = resolve_local_ref(root, ref->get_ref<const std::string&>());
    if (current == nullptr) throw std::logic_error("jsonschema: unchecked $ref " + ref->dump());
  }
  return *current;
}

// ---------------------------------------------------------------------------
// Text: code points and patterns

// Code points of UTF-8 text. A malformed byte decodes as one U+FFFD, so strings
// built in code (nlohmann checks only parsed text) never make validation throw.
std::u32string decode_utf8(std::string_view text) {
  std::u32string code_points;
  std::size_t i = 0;
  while (i < text.size()) {
    const auto lead = static_cast<unsigned char>(text[i]);
    std::size_t length = 0;
    char32_t code_point = 0;
    if (lead < 0x80) {
      length = 1;
      code_point = lead;
    } else if ((lead >> 5) == 0x6) {
      length = 2;
      code_point = lead & 0x1Fu;
    } else if ((lead >> 4) == 0xE) {
      length = 3;
      code_point = lead & 0x0Fu;
    } else if ((lead >> 3) == 0x1E) {
      length = 4;
      code_point = lead & 0x07u;
    }
    bool well_formed = length != 0 && i + length <= text.size();
    for (std::size_t k = 1; well_formed && k < length; ++k) {
      const auto next = static_cast<unsigned char>(text[i + k]);
      well_formed = (next & 0xC0u) == 0x80u;
      code_point = (code_point << 6) | (next & 0x3Fu);
    }
    if (well_formed) {
      code_points += code_point;
      i += length;
    } else {
      code_points += U'\uFFFD';
      i += 1;
    }
  }
  return code_points;
}

// Patterns are matched per code point (so "^.{3}$" accepts "日本語", as in
// ECMAScript), which std::wregex gives only where wchar_t holds a code point.
static_assert(sizeof(wchar_t) == sizeof(char32_t), "wchar_t must hold a Unicode code point");

std::wstring widen(std::string_view text) {
  const std::u32string code_points = decode_utf8(text);
  std::wstring wide;
  wide.reserve(code_points.size());
  for (const char32_t c : code_points) wide += static_cast<wchar_t>(c);
  return wide;
}

// Compiled once per thread and pattern, so repeated validation stays cheap and
// concurrent validators need no lock. Throws std::regex_error for a bad pattern.
const std::wregex& compiled_pattern(const std::string& pattern) {
  thread_local std::unordered_map<std::string, std::wregex> cache;
  auto entry = cache.find(pattern);
  if (entry == cache.end()) {
    entry =
        cache.emplace(pattern, std::wregex(widen(pattern), std::regex_constants::ECMAScript)).first;
  }
  return entry->second;
}

// JSON Schema patterns are unanchored: "a+" accepts "xaax".
bool matches_pattern(const std::string& pattern, const std::string& text) {
  return std::regex_search(widen(text), compiled_pattern(pattern));
}

// ---------------------------------------------------------------------------
// Numbers

bool is_integral(const json& value) {
  if (value.is_number_integer()) return true;
  if (!value.is_number_float()) return false;
  const double number = value.get<double>();
  return std::isfinite(number) && std::trunc(number) == number;
}

bool is_negative_integer(const json& value) {
  return !value.is_number_unsigned() && value.get<std::int64_t>() < 0;
}

// -1, 0 or 1 as a is below, equal to or above b: exact for any mix of int64 and
// uint64 (nlohmann parses non-negative literals as unsigned), as doubles otherwise.
int compare_numbers(const json& a, const json& b) {
  if (a.is_number_integer() && b.is_number_integer()) {
    const bool a_negative = is_negative_integer(a);
    if (a_negative != is_negative_integer(b)) return a_negative ? -1 : 1;
    if (a_negative) {
      const auto x = a.get<std::int64_t>();
      const auto y = b.get<std::int64_t>();
      return (x > y) - (x < y);
    }
    const auto x = a.get<std::uint64_t>();
    const auto y = b.get<std::uint64_t>();
    return (x > y) - (x < y);
  }
  const double x = a.get<double>();
  const double y = b.get<double>();
  return (x > y) - (x < y);
}

std::uint64_t integer_magnitude(const json& value) {
  if (value.is_number_unsigned()) return value.get<std::uint64_t>();
  const auto signed_value = value.get<std::int64_t>();
  return signed_value < 0 ? static_cast<std::uint64_t>(-(signed_value + 1)) + 1
                          : static_cast<std::uint64_t>(signed_value);
}

// Integers divide exactly. Otherwise the quotient must lie within 1e-12
// (relative) of an integer: decimal divisors have no exact binary form, and
// 0.0075 / 0.0001 evaluates to 74.99999999999999. A quotient that overflows
// is no multiple.
bool is_multiple_of(const json& value, const json& divisor) {
  if (value.is_number_integer() && divisor.is_number_integer()) {
    return integer_magnitude(value) % integer_magnitude(divisor) == 0;
  }
  const double quotient = value.get<double>() / divisor.get<double>();
  if (!std::isfinite(quotient)) return false;
  return std::abs(quotient - std::round(quotient)) <= 1e-12 * std::max(1.0, std::abs(quotient));
}

// A count keyword's value (minLength, maxItems, ...); the constructor checked
// it is a non-negative integer, though possibly written as 2.0.
std::uint64_t count_value(const json& value) {
  if (value.is_number_unsigned()) return value.get<std::uint64_t>();
  if (value.is_number_integer()) return static_cast<std::uint64_t>(value.get<std::int64_t>());
  const double number = value.get<double>();
  return number >= 18446744073709551615.0 ? UINT64_MAX : static_cast<std::uint64_t>(number);
}

// ---------------------------------------------------------------------------
// Message pieces

// A value as a message shows it: compact JSON, echoed (engine/error.hpp: a value of a
// megabyte is shown by its first characters and its size).
std::string quote(const json& value, std::size_t max_chars = kMaxEchoedChars) {
  return echoed(value.dump(-1, ' ', false, json::error_handler_t::replace), max_chars);
}

std::string kind_of(const json& value) {
  switch (value.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float:
      return "a number";
    case json::value_t::string:
      return "a string";
    case json::value_t::array:
      return "an array";
    case json::value_t::object:
      return "an object";
    default:
      return "a value of no JSON type";
  }
}

// A "type" keyword's word as a phrase: "integer" -> "an integer".
std::string type_phrase(const std::string& type) {
  if (type == "null") return "null";
  if (type == "integer" || type == "object" || type == "array") return "an " + type;
  return "a " + type;
}

// "a", "a or b", "a, b or c".
std::string either(const std::vector<std::string>& phrases) {
  std::string joined;
  for (std::size_t i = 0; i < phrases.size(); ++i) {
    if (i > 0) joined += i + 1 == phrases.size() ? " or " : ", ";
    joined += phrases[i];
  }
  return joined;
}

std::string count_of(std::uint64_t count, const std::string& noun) {
  return std::to_string(count) + " " + noun + (count == 1 ? "" : "s");
}

// ---------------------------------------------------------------------------
// Schema checking, done once by the constructor

// How a keyword's value must look.
enum class Form {
  kSchema,          // one subschema
  kSchemaMap,       // name -> subschema (properties, definitions)
  kPatternMap,      // regex -> subschema
  kSchemaList,      // non-empty array of subschemas
  kItems,           // subschema or array of subschemas
  kDependencies,    // name -> array of names or subschema
  kTypes,           // type word or array of type words
  kArray,           // any array (enum)
  kAnyValue,        // any JSON value (const)
  kNames,           // array of strings (required)
  kCount,           // non-negative integer
  kNumber,          // number
  kPositiveNumber,  // number above zero
  kBoolean,         // true or false
  kPattern,         // ECMAScript regex source
  kReference,       // local $ref
};

struct Keyword {
  std::string_view name;
  Form form;
};

// The draft-07 keywords this validator evaluates.
constexpr Keyword kKeywords[] = {
    {"$ref", Form::kReference},
    {"additionalItems", Form::kSchema},
    {"additionalProperties", Form::kSchema},
    {"allOf", Form::kSchemaList},
    {"anyOf", Form::kSchemaList},
    {"const", Form::kAnyValue},
    {"contains", Form::kSchema},
    {"definitions", Form::kSchemaMap},
    {"dependencies", Form::kDependencies},
    {"else", Form::kSchema},
    {"enum", Form::kArray},
    {"exclusiveMaximum", Form::kNumber},
    {"exclusiveMinimum", Form::kNumber},
    {"if", Form::kSchema},
    {"items", Form::kItems},
    {"maxItems", Form::kCount},
    {"maxLength", Form::kCount},
    {"maxProperties", Form::kCount},
    {"maximum", Form::kNumber},
    {"minItems", Form::kCount},
    {"minLength", Form::kCount},
    {"minProperties", Form::kCount},
    {"minimum", Form::kNumber},
    {"multipleOf", Form::kPositiveNumber},
    {"not", Form::kSchema},
    {"oneOf", Form::kSchemaList},
    {"pattern", Form::kPattern},
    {"patternProperties", Form::kPatternMap},
    {"properties", Form::kSchemaMap},
    {"propertyNames", Form::kSchema},
    {"required", Form::kNames},
    {"then", Form::kSchema},
    {"type", Form::kTypes},
    {"uniqueItems", Form::kBoolean},
};

// Keywords that carry no assertion: draft-07's annotations, `format` (not
// asserted), and "x-" extensions.
bool is_annotation(std::string_view keyword) {
  constexpr std::string_view kAnnotations[] = {
      "$comment", "$id",    "$schema",  "default", "description",
      "examples", "format", "readOnly", "title",   "writeOnly",
  };
  return keyword.starts_with("x-") || std::find(std::begin(kAnnotations), std::end(kAnnotations),
                                                keyword) != std::end(kAnnotations);
}

std::optional<Form> form_of(std::string_view keyword) {
  for (const Keyword& known : kKeywords) {
    if (known.name == keyword) return known.form;
  }
  return std::nullopt;
}

std::string supported_keywords() {
  std::string names;
  for (const Keyword& known : kKeywords)
    names += (names.empty() ? "" : ", ") + std::string(known.name);
  return names;
}

bool is_type_word(const json& word) {
  constexpr std::string_view kTypeWords[] = {"array",  "boolean", "integer", "null",
                                             "number", "object",  "string"};
  return word.is_string() && std::find(std::begin(kTypeWords), std::end(kTypeWords),
                                       word.get_ref<const std::string&>()) != std::end(kTypeWords);
}

// Subschemas evaluated against the same instance location as `schema`. A cycle
// among these would recurse without consuming the instance, i.e. forever.
std::vector<const json*> same_location_subschemas(const json& root, const json& schema) {
  std::vector<const json*> subschemas;
  if (!schema.is_object()) return subschemas;
  if (const auto ref = schema.find("$ref"); ref != schema.end()) {
    subschemas.push_back(resolve_local_ref(root, ref->get_ref<const std::string&>()));
    return subschemas;  // draft-07: $ref replaces its siblings
  }
  for (const char* keyword : {"allOf", "anyOf", "oneOf"}) {
    if (const auto list = schema.find(keyword); list != schema.end()) {
      for (const json& branch : *list) subschemas.push_back(&branch);
    }
  }
  for (const char* keyword : {"not", "if", "then", "else"}) {
    if (const auto branch = schema.find(keyword); branch != schema.end()) {
      subschemas.push_back(&*branch);
    }
  }
  if (const auto dependencies = schema.find("dependencies"); dependencies != schema.end()) {
    for (const json& dependency : *dependencies) {
      if (!dependency.is_array()) subschemas.push_back(&dependency);
    }
  }
  return subschemas;
}

// Rejects, with an Error at the schema location, any schema
// this validator could not evaluate as draft-07 prescribes: unknown keywords
// (so a misspelt "maximun" is an error, not a silently missing bound),
// malformed keyword values, bad patterns, non-local or dangling $ref, and
// reference cycles that never descend into the instance.
class SchemaChecker {
 public:
  explicit SchemaChecker(const json& root) : root_(root) {}

  void check_document() {
    check(root_, "");
    std::unordered_map<const json*, bool> finished;
    for (const json* schema : order_) reject_cycles_from(*schema, finished);
  }

 private:
  [[noreturn]] static void reject(const std::string& at, const std::string& what) {
    // Kind failed: a schema is the installation's, never a user's input.
    throw Error(ErrorKind::failed, at, what);
  }

  void check(const json& schema, const std::string& at) {
    if (!locations_.emplace(&schema, at).second) return;  // reached again through a $ref
    order_.push_back(&schema);
    if (schema.is_boolean()) return;
    if (!schema.is_object()) {
      reject(at, "a schema must be an object or a boolean, got " + kind_of(schema));
    }
    for (auto member = schema.begin(); member != schema.end(); ++member) {
      if (is_annotation(member.key())) continue;
      const auto form = form_of(member.key());
      if (!form) {
        reject(at, "unknown keyword \"" + member.key() + "\" (supported: " + supported_keywords() +
                       "; ignored: annotations and \"x-\" extensions)");
      }
      check_keyword(member.key(), *form, member.value(), child_pointer(at, member.key()));
    }
  }

  void check_keyword(const std::string& keyword, Form form, const json& value,
                     const std::string& at) {
    switch (form) {
      case Form::kSchema:
        check(value, at);
        return;
      case Form::kSchemaMap:
      case Form::kPatternMap:
        if (!value.is_object()) reject(at, keyword + " must be an object, got " + kind_of(value));
        for (auto member = value.begin(); member != value.end(); ++member) {
          if (form == Form::kPatternMap)
            check_pattern(member.key(), child_pointer(at, member.key()));
          check(member.value(), child_pointer(at, member.key()));
        }
        return;
      case Form::kSchemaList:
        if (!value.is_array() || value.empty()) {
          reject(at, keyword + " must be a non-empty array of schemas");
        }
        for (std::size_t i = 0; i < value.size(); ++i) check(value[i], child_pointer(at, i));
        return;
      case Form::kItems:
        if (!value.is_array()) {
          check(value, at);
          return;
        }
        for (std::size_t i = 0; i < value.size(); ++i) check(value[i], child_pointer(at, i));
        return;
      case Form::kDependencies:
        if (!value.is_object()) reject(at, "dependencies must be an object, got " + kind_of(value));
        for (auto member = value.begin(); member != value.end(); ++member) {
          if (member.value().is_array()) {
            check_names(member.value(), child_pointer(at, member.key()));
          } else {
            check(member.value(), child_pointer(at, member.key()));
          }
        }
        return;
      case Form::kTypes:
        check_types(value, at);
        return;
      case Form::kArray:
        if (!value.is_array()) reject(at, keyword + " must be an array, got " + kind_of(value));
        return;
      case Form::kAnyValue:
        return;
      case Form::kNames:
        check_names(value, at);
        return;
      case Form::kCount:
        if (!is_integral(value) || compare_numbers(value, json(0)) < 0) {
          reject(at, keyword + " must be a non-negative integer, got " + quote(value));
        }
        return;
      case Form::kNumber:
        if (value.is_boolean()) {
          reject(at, keyword + " is a number in draft-07 (the bound itself, e.g. \"" + keyword +
                         "\": 2.9), not draft-04's boolean");
        }
        if (!value.is_number()) reject(at, keyword + " must be a number, got " + kind_of(value));
        return;
      case Form::kPositiveNumber:
        if (!value.is_number() || compare_numbers(value, json(0)) <= 0) {
          reject(at, keyword + " must be a number above 0, got " + quote(value));
        }
        return;
      case Form::kBoolean:
        if (!value.is_boolean())
          reject(at, keyword + " must be true or false, got " + quote(value));
        return;
      case Form::kPattern:
        if (!value.is_string()) reject(at, "pattern must be a string, got " + kind_of(value));
        check_pattern(value.get_ref<const std::string&>(), at);
        return;
      case Form::kReference:
        check_reference(value, at);
        return;
    }
  }

  static void check_pattern(const std::string& pattern, const std::string& at) {
    try {
      compiled_pattern(pattern);
    } catch (const std::regex_error& error) {
      reject(at,
             "\"" + pattern + "\" is not an ECMAScript regular expression (" + error.what() + ")");
    }
  }

  static void check_names(const json& value, const std::string& at) {
    const bool all_strings =
        value.is_array() &&
        std::all_of(value.begin(), value.end(), [](const json& name) { return name.is_string(); });
    if (!all_strings) reject(at, "expected an array of field names, got " + quote(value));
  }

  static void check_types(const json& value, const std::string& at) {
    const std::string accepted =
        "\"array\", \"boolean\", \"integer\", \"null\", \"number\", \"object\" or \"string\"";
    if (value.is_string()) {
      if (!is_type_word(value)) reject(at, quote(value) + " is not a type; use " + accepted);
      return;
    }
    if (!value.is_array() || value.empty()) {
      reject(at, "type must be a type name or a non-empty array of them, got " + quote(value));
    }
    for (const json& word : value) {
      if (!is_type_word(word)) reject(at, quote(word) + " is not a type; use " + accepted);
    }
  }

  void check_reference(const json& value, const std::string& at) {
    if (!value.is_string()) reject(at, "$ref must be a string, got " + kind_of(value));
    const std::string& ref = value.get_ref<const std::string&>();
    if (ref.empty() || ref.front() != '#') {
      reject(at, "$ref \"" + ref +
                     "\" is not local; only references into this document (\"#\", "
                     "\"#/definitions/name\") are supported");
    }
    const auto pointer = ref_pointer(ref);
    if (!pointer) {
      reject(at, "$ref \"" + ref +
                     "\" is not a JSON pointer fragment (such as \"#/definitions/name\")");
    }
    const json* target = resolve_local_ref(root_, ref);
    if (target == nullptr) reject(at, "$ref \"" + ref + "\" names nothing in this document");
    check(*target, *pointer);
  }

  void reject_cycles_from(const json& schema,
                          std::unordered_map<const json*, bool>& finished) const {
    const auto [entry, first_visit] = finished.emplace(&schema, false);
    if (!first_visit) {
      if (!entry->second) {
        reject(locations_.at(&schema),
               "this schema reaches itself through $ref, allOf, anyOf, oneOf, not, if/then/else or "
               "dependencies without descending into the instance, so validation would not end");
      }
      return;
    }
    for (const json* subschema : same_location_subschemas(root_, schema)) {
      reject_cycles_from(*subschema, finished);
    }
    finished[&schema] = true;
  }

  const json& root_;
  std::unordered_map<const json*, std::string> locations_;  // each checked schema, for messages
  std::vector<const json*> order_;                          // the same, in the order checked
};

// ---------------------------------------------------------------------------
// Evaluation

struct Finding {
  std::string pointer;
  std::string message;
  // How many instance tokens below the root the problem was found. A missing
  // member counts at its parent's depth: the parent is what lacks it.
  std::size_t depth;
  std::string accepted = "";  // Violation::accepted
};

// A finding's message with what it accepts, for a summary that quotes it in its own text.
std::string with_accepted(const Finding& finding) {
  return finding.accepted.empty() ? finding.message
                                  : finding.message + " (accepted: " + finding.accepted + ")";
}
using Findings = std::vector<Finding>;

class Evaluator {
 public:
  explicit Evaluator(const json& root) : root_(root) {}

  // Appends to `out` every way `instance`, found at pointer `at` and `depth`,
  // fails `schema`.
  void check(const json& schema, const json& instance, const std::string& at, std::size_t depth,
             Findings& out) const {
    if (schema.is_boolean()) {
      if (!schema.get<bool>()) out.push_back({at, "no value is allowed here", depth});
      return;
    }
    if (schema.contains("$ref")) {  // draft-07: $ref replaces its siblings
      check(dereferenced(root_, schema), instance, at, depth, out);
      return;
    }
    check_type(schema, instance, at, depth, out);
    check_value(schema, instance, at, depth, out);
    if (instance.is_number()) check_number(schema, instance, at, depth, out);
    if (instance.is_string()) check_string(schema, instance, at, depth, out);
    if (instance.is_array()) check_array(schema, instance, at, depth, out);
    if (instance.is_object()) check_object(schema, instance, at, depth, out);
    check_combinations(schema, instance, at, depth, out);
  }

 private:
  bool accepts(const json& schema, const json& instance, const std::string& at,
               std::size_t depth) const {
    Findings findings;
    check(schema, instance, at, depth, findings);
    return findings.empty();
  }

  static bool has_type(const json& instance, const std::string& type) {
    if (type == "integer") return is_integral(instance);
    if (type == "number") return instance.is_number();
    if (type == "string") return instance.is_string();
    if (type == "object") return instance.is_object();
    if (type == "array") return instance.is_array();
    if (type == "boolean") return instance.is_boolean();
    return instance.is_null();
  }

  static void check_type(const json& schema, const json& instance, const std::string& at,
                         std::size_t depth, Findings& out) {
    const auto type = schema.find("type");
    if (type == schema.end()) return;
    std::vector<std::string> words;
    if (type->is_string()) {
      words.push_back(type->get<std::string>());
    } else {
      for (const json& word : *type) words.push_back(word.get<std::string>());
    }
    if (std::any_of(words.begin(), words.end(),
                    [&](const std::string& word) { return has_type(instance, word); })) {
      return;
    }
    std::vector<std::string> phrases;
    for (const std::string& word : words) phrases.push_back(type_phrase(word));
    const bool wanted_integer = std::find(words.begin(), words.end(), "integer") != words.end();
    // 1.5 where an integer is wanted: show the number, "a number" would confuse.
    const std::string got =
        instance.is_number() && wanted_integer ? quote(instance) : kind_of(instance);
    out.push_back({at, "expected " + either(phrases) + ", got " + got, depth});
  }

  static void check_value(const json& schema, const json& instance, const std::string& at,
                          std::size_t depth, Findings& out) {
    if (const auto choices = schema.find("enum"); choices != schema.end()) {
      if (std::find(choices->begin(), choices->end(), instance) == choices->end()) {
        out.push_back({at,
                       quote(instance) + " is not one of " +
                           choices->dump(-1, ' ', false, json::error_handler_t::replace),
                       depth});
      }
    }
    if (const auto constant = schema.find("const"); constant != schema.end()) {
      if (*constant != instance) {
        out.push_back({at,
                       "expected exactly " +
                           constant->dump(-1, ' ', false, json::error_handler_t::replace) +
                           ", got " + quote(instance),
                       depth});
      }
    }
  }

  static void check_number(const json& schema, const json& instance, const std::string& at,
                           std::size_t depth, Findings& out) {
    const auto bound_fails = [&](const char* keyword, auto fails, const char* phrase) {
      const auto bound = schema.find(keyword);
      if (bound != schema.end() && fails(compare_numbers(instance, *bound))) {
        out.push_back({at, instance.dump() + phrase + bound->dump(), depth});
      }
    };
    bound_fails(
        "minimum", [](int order) { return order < 0; }, " is below the minimum ");
    bound_fails(
        "maximum", [](int order) { return order > 0; }, " is above the maximum ");
    bound_fails(
        "exclusiveMinimum", [](int order) { return order <= 0; },
        " is not above the exclusive minimum ");
    bound_fails(
        "exclusiveMaximum", [](int order) { return order >= 0; },
        " is not below the exclusive maximum ");
    if (const auto divisor = schema.find("multipleOf"); divisor != schema.end()) {
      if (!is_multiple_of(instance, *divisor)) {
        out.push_back({at, instance.dump() + " is not a multiple of " + divisor->dump(), depth});
      }
    }
  }

  static void check_string(const json& schema, const json& instance, const std::string& at,
                           std::size_t depth, Findings& out) {
    const std::string& text = instance.get_ref<const std::string&>();
    const std::uint64_t length = decode_utf8(text).size();
    if (const auto minimum = schema.find("minLength"); minimum != schema.end()) {
      if (length < count_value(*minimum)) {
        out.push_back({at,
                       quote(instance) + " has " + count_of(length, "character") +
                           ", expected at least " + count_of(count_value(*minimum), "character"),
                       depth});
      }
    }
    if (const auto maximum = schema.find("maxLength"); maximum != schema.end()) {
      if (length > count_value(*maximum)) {
        out.push_back({at,
                       quote(instance) + " has " + count_of(length, "character") +
                           ", expected at most " + count_of(count_value(*maximum), "character"),
                       depth});
      }
    }
    if (const auto pattern = schema.find("pattern"); pattern != schema.end()) {
      const std::string& source = pattern->get_ref<const std::string&>();
      if (!matches_pattern(source, text)) {
        out.push_back({at, quote(instance) + " does not match the pattern " + source, depth});
      }
    }
  }

  void check_array(const json& schema, const json& instance, const std::string& at,
                   std::size_t depth, Findings& out) const {
    const std::size_t size = instance.size();
    if (const auto items = schema.find("items"); items != schema.end()) {
      if (items->is_array()) {
        const std::size_t positional = std::min(size, items->size());
        for (std::size_t i = 0; i < positional; ++i) {
          check((*items)[i], instance[i], child_pointer(at, i), depth + 1, out);
        }
        check_additional_items(schema, *items, instance, at, depth, out);
      } else {
        for (std::size_t i = 0; i < size; ++i) {
          check(*items, instance[i], child_pointer(at, i), depth + 1, out);
        }
      }
    }
    if (const auto minimum = schema.find("minItems"); minimum != schema.end()) {
      if (size < count_value(*minimum)) {
        out.push_back({at,
                       "has " + count_of(size, "item") + ", expected at least " +
                           count_of(count_value(*minimum), "item"),
                       depth});
      }
    }
    if (const auto maximum = schema.find("maxItems"); maximum != schema.end()) {
      if (size > count_value(*maximum)) {
        out.push_back({at,
                       "has " + count_of(size, "item") + ", expected at most " +
                           count_of(count_value(*maximum), "item"),
                       depth});
      }
    }
    if (const auto unique = schema.find("uniqueItems");
        unique != schema.end() && unique->get<bool>()) {
      for (std::size_t i = 1; i < size; ++i) {
        for (std::size_t j = 0; j < i; ++j) {
          if (instance[i] == instance[j]) {
            out.push_back({child_pointer(at, i),
                           "item " + std::to_string(i) + " repeats item " + std::to_string(j) +
                               " (items must be unique)",
                           depth + 1});
            break;
          }
        }
      }
    }
    if (const auto contains = schema.find("contains"); contains != schema.end()) {
      check_contains(*contains, instance, at, depth, out);
    }
  }

  // additionalItems governs the items past an array-form "items".
  void check_additional_items(const json& schema, const json& items, const json& instance,
                              const std::string& at, std::size_t depth, Findings& out) const {
    const auto additional = schema.find("additionalItems");
    if (additional == schema.end()) return;
    for (std::size_t i = items.size(); i < instance.size(); ++i) {
      if (additional->is_boolean() && !additional->get<bool>()) {
        out.push_back({child_pointer(at, i),
                       "unexpected item " + std::to_string(i) + " (at most " +
                           count_of(items.size(), "item") + " accepted)",
                       depth + 1});
        return;  // one finding says it; the rest would repeat it
      }
      check(*additional, instance[i], child_pointer(at, i), depth + 1, out);
    }
  }

  void check_contains(const json& contains, const json& instance, const std::string& at,
                      std::size_t depth, Findings& out) const {
    for (std::size_t i = 0; i < instance.size(); ++i) {
      if (accepts(contains, instance[i], child_pointer(at, i), depth + 1)) return;
    }
    if (instance.empty()) {
      out.push_back(
          {at,
           "expected at least one item accepted by " + quote(contains, 80) + ", got an empty array",
           depth});
      return;
    }
    Findings first;
    check(contains, instance[0], child_pointer(at, 0), depth + 1, first);
    out.push_back({at,
                   "no item is accepted by " + quote(contains, 80) +
                       " (item 0: " + with_accepted(first.front()) + ")",
                   depth});
  }

  void check_object(const json& schema, const json& instance, const std::string& at,
                    std::size_t depth, Findings& out) const {
    const auto properties = schema.find("properties");
    const auto patterns = schema.find("patternProperties");
    const auto additional = schema.find("additionalProperties");
    for (auto member = instance.begin(); member != instance.end(); ++member) {
      const std::string& name = member.key();
      const std::string member_at = child_pointer(at, name);
      bool declared = false;
      if (properties != schema.end()) {
        if (const auto property = properties->find(name); property != properties->end()) {
          declared = true;
          check(*property, member.value(), member_at, depth + 1, out);
        }
      }
      if (patterns != schema.end()) {
        for (auto pattern = patterns->begin(); pattern != patterns->end(); ++pattern) {
          if (matches_pattern(pattern.key(), name)) {
            declared = true;
            check(pattern.value(), member.value(), member_at, depth + 1, out);
          }
        }
      }
      if (declared || additional == schema.end()) continue;
      if (additional->is_boolean() && !additional->get<bool>()) {
        const std::string accepted = accepted_fields(properties, patterns, schema.end());
        out.push_back({member_at,
                       "unknown field " + quote(json(name)) +
                           (accepted.empty() ? " (this object accepts no fields)" : ""),
                       depth + 1, accepted});
      } else {
        check(*additional, member.value(), member_at, depth + 1, out);
      }
    }
    if (const auto required = schema.find("required"); required != schema.end()) {
      for (const json& name : *required) {
        const std::string& field = name.get_ref<const std::string&>();
        if (!instance.contains(field)) {
          out.push_back({child_pointer(at, field), "missing required field " + quote(name), depth});
        }
      }
    }
    if (const auto names = schema.find("propertyNames"); names != schema.end()) {
      for (auto member = instance.begin(); member != instance.end(); ++member) {
        const std::string member_at = child_pointer(at, member.key());
        Findings findings;
        check(*names, json(member.key()), member_at, depth + 1, findings);
        for (Finding& finding : findings) {
          out.push_back({member_at,
                         "field name " + quote(json(member.key())) + ": " + finding.message,
                         depth + 1, finding.accepted});
        }
      }
    }
    const std::uint64_t size = instance.size();
    if (const auto minimum = schema.find("minProperties"); minimum != schema.end()) {
      if (size < count_value(*minimum)) {
        out.push_back({at,
                       "has " + count_of(size, "field") + ", expected at least " +
                           count_of(count_value(*minimum), "field"),
                       depth});
      }
    }
    if (const auto maximum = schema.find("maxProperties"); maximum != schema.end()) {
      if (size > count_value(*maximum)) {
        out.push_back({at,
                       "has " + count_of(size, "field") + ", expected at most " +
                           count_of(count_value(*maximum), "field"),
                       depth});
      }
    }
    if (const auto dependencies = schema.find("dependencies"); dependencies != schema.end()) {
      check_dependencies(*dependencies, instance, at, depth, out);
    }
  }

  // What additionalProperties: false leaves accepted, e.g. "a, b, c"; "" for none.
  static std::string accepted_fields(json::const_iterator properties, json::const_iterator patterns,
                                     json::const_iterator none) {
    std::vector<std::string> accepted;
    if (properties != none) {
      for (auto property = properties->begin(); property != properties->end(); ++property) {
        accepted.push_back(property.key());
      }
    }
    if (patterns != none) {
      for (auto pattern = patterns->begin(); pattern != patterns->end(); ++pattern) {
        accepted.push_back("names matching " + pattern.key());
      }
    }
    std::string listed;
    for (std::size_t i = 0; i < accepted.size(); ++i) listed += (i > 0 ? ", " : "") + accepted[i];
    return listed;
  }

  void check_dependencies(const json& dependencies, const json& instance, const std::string& at,
                          std::size_t depth, Findings& out) const {
    for (auto dependency = dependencies.begin(); dependency != dependencies.end(); ++dependency) {
      const std::string& trigger = dependency.key();
      if (!instance.contains(trigger)) continue;
      const std::string because = " (because field " + quote(json(trigger)) + " is present)";
      if (dependency.value().is_array()) {
        for (const json& name : dependency.value()) {
          const std::string& field = name.get_ref<const std::string&>();
          if (!instance.contains(field)) {
            out.push_back({child_pointer(at, field),
                           "missing required field " + quote(name) + because, depth});
          }
        }
        continue;
      }
      Findings findings;
      check(dependency.value(), instance, at, depth, findings);
      for (Finding& finding : findings) {
        finding.message += because;
        out.push_back(std::move(finding));
      }
    }
  }

  void check_combinations(const json& schema, const json& instance, const std::string& at,
                          std::size_t depth, Findings& out) const {
    if (const auto all = schema.find("allOf"); all != schema.end()) {
      for (const json& branch : *all) check(branch, instance, at, depth, out);
    }
    if (const auto any = schema.find("anyOf"); any != schema.end()) {
      std::vector<Findings> failures;
      for (const json& branch : *any) {
        Findings findings;
        check(branch, instance, at, depth, findings);
        if (findings.empty()) {
          failures.clear();
          break;
        }
        failures.push_back(std::move(findings));
      }
      if (!failures.empty()) report_no_alternative(failures, at, depth, out);
    }
    if (const auto one = schema.find("oneOf"); one != schema.end()) {
      check_one_of(*one, instance, at, depth, out);
    }
    if (const auto negated = schema.find("not"); negated != schema.end()) {
      if (accepts(*negated, instance, at, depth)) {
        out.push_back({at, quote(instance) + " must not match " + quote(*negated, 80), depth});
      }
    }
    if (const auto condition = schema.find("if"); condition != schema.end()) {
      const auto branch = schema.find(accepts(*condition, instance, at, depth) ? "then" : "else");
      if (branch != schema.end()) check(*branch, instance, at, depth, out);
    }
  }

  void check_one_of(const json& branches, const json& instance, const std::string& at,
                    std::size_t depth, Findings& out) const {
    std::vector<Findings> failures;
    std::vector<std::string> matched;
    for (std::size_t i = 0; i < branches.size(); ++i) {
      Findings findings;
      check(branches[i], instance, at, depth, findings);
      if (findings.empty()) {
        matched.push_back(alternative_label(branches[i], i));
      } else {
        failures.push_back(std::move(findings));
      }
    }
    if (matched.empty()) {
      report_no_alternative(failures, at, depth, out);
    } else if (matched.size() > 1) {
      std::string listed;
      for (std::size_t i = 0; i < matched.size(); ++i) {
        if (i > 0) listed += i + 1 == matched.size() ? " and " : ", ";
        listed += matched[i];
      }
      out.push_back({at,
                     "matches alternatives " + listed + " of " + std::to_string(branches.size()) +
                         ", but must match exactly one",
                     depth});
    }
  }

  // "2 (Hertz contact)" from the alternative's title, else "2 ({"required":["mass_kg"]})".
  std::string alternative_label(const json& branch, std::size_t index) const {
    std::string label = quote(branch);
    if (const json& resolved = dereferenced(root_, branch); resolved.is_object()) {
      const auto title = resolved.find("title");
      if (title != resolved.end() && title->is_string()) label = title->get<std::string>();
    }
    return std::to_string(index + 1) + " (" + label + ")";
  }

  // The most useful account of an instance no alternative accepts. When
  // exactly one alternative got furthest into the instance (its type and shape
  // fit, something inside did not), the author most likely meant that one:
  // report its findings. Otherwise list what each alternative wanted.
  static void report_no_alternative(const std::vector<Findings>& failures, const std::string& at,
                                    std::size_t depth, Findings& out) {
    const auto reach = [](const Findings& findings) {
      std::size_t deepest = 0;
      for (const Finding& finding : findings) deepest = std::max(deepest, finding.depth);
      return deepest;
    };
    std::size_t furthest = 0;
    for (const Findings& findings : failures) furthest = std::max(furthest, reach(findings));
    const auto furthest_count = std::count_if(
        failures.begin(), failures.end(), [&](const Findings& f) { return reach(f) == furthest; });
    if (furthest > depth && furthest_count == 1) {
      const auto chosen = std::find_if(failures.begin(), failures.end(),
                                       [&](const Findings& f) { return reach(f) == furthest; });
      out.insert(out.end(), chosen->begin(), chosen->end());
      return;
    }
    std::string summary =
        "matches none of the " + std::to_string(failures.size()) + " accepted alternatives:";
    for (std::size_t i = 0; i < failures.size(); ++i) {
      summary += (i > 0 ? ";" : "") + std::string(" (") + std::to_string(i + 1) + ") ";
      for (std::size_t k = 0; k < failures[i].size(); ++k) {
        const Finding& finding = failures[i][k];
        if (k > 0) summary += ", and ";
        if (finding.depth > depth) summary += "at " + finding.pointer + ": ";
        summary += with_accepted(finding);
      }
    }
    out.push_back({at, summary, depth});
  }

  const json& root_;
};

// ---------------------------------------------------------------------------
// Locations

// The subschema `schema` declares for the member or item named `token`, or
// nullptr: properties, then patternProperties, then items (for an index), then
// an object-form additionalProperties, then the first allOf/anyOf/oneOf branch
// that declares it. `visited` stops a branch that refers back to its parent.
const json* declared_child(const json& root, const json& schema, const std::string& token,
                           std::vector<const json*>& visited) {
  const json& resolved = dereferenced(root, schema);
  if (!resolved.is_object()) return nullptr;
  if (std::find(visited.begin(), visited.end(), &resolved) != visited.end()) return nullptr;
  visited.push_back(&resolved);
  if (const auto properties = resolved.find("properties"); properties != resolved.end()) {
    if (const auto property = properties->find(token); property != properties->end()) {
      return &*property;
    }
  }
  if (const auto patterns = resolved.find("patternProperties"); patterns != resolved.end()) {
    for (auto pattern = patterns->begin(); pattern != patterns->end(); ++pattern) {
      if (matches_pattern(pattern.key(), token)) return &pattern.value();
    }
  }
  const auto items = resolved.find("items");
  const auto index = array_index(token);
  if (items != resolved.end() && index) {
    if (!items->is_array()) return &*items;
    if (*index < items->size()) return &(*items)[*index];
    const auto additional = resolved.find("additionalItems");
    if (additional != resolved.end() && additional->is_object()) return &*additional;
  }
  if (const auto additional = resolved.find("additionalProperties");
      additional != resolved.end() && additional->is_object()) {
    return &*additional;
  }
  for (const char* keyword : {"allOf", "anyOf", "oneOf"}) {
    const auto branches = resolved.find(keyword);
    if (branches == resolved.end()) continue;
    for (const json& branch : *branches) {
      if (const json* child = declared_child(root, branch, token, visited)) return child;
    }
  }
  return nullptr;
}

}  // namespace

Validator::Validator(nlohmann::json schema) : schema_(std::move(schema)) {
  SchemaChecker(schema_).check_document();
}

std::vector<Violation> Validator::validate(const nlohmann::json& instance) const {
  Findings findings;
  Evaluator(schema_).check(schema_, instance, "", 0, findings);
  // allOf branches may repeat each other (two that require the same field).
  std::vector<Violation> violations;
  std::set<std::pair<std::string, std::string>> reported;
  for (Finding& finding : findings) {
    if (reported.emplace(finding.pointer, finding.message).second) {
      violations.push_back(
          {std::move(finding.pointer), std::move(finding.message), std::move(finding.accepted)});
    }
  }
  return violations;
}

const nlohmann::json* Validator::subschema_at(const std::string& pointer) const {
  const auto tokens = split_pointer(pointer);
  if (!tokens) return nullptr;
  const json* schema = &dereferenced(schema_, schema_);
  for (const std::string& token : *tokens) {
    std::vector<const json*> visited;
    schema = declared_child(schema_, *schema, token, visited);
    if (schema == nullptr) return nullptr;
  }
  schema = &dereferenced(schema_, *schema);
  // `false` admits no value, so no instance has this location.
  if (schema->is_boolean() && !schema->get<bool>()) return nullptr;
  return schema;
}

}  // namespace granudamp::jsonschema
