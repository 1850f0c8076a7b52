#include "engine/io/overrides.hpp"

#include <algorithm>

#include "engine/io/json_text.hpp"
#include "jsonschema/describe.hpp"
#include "jsonschema/pointer.hpp"

namespace granudamp::io {
namespace {

using jsonschema::child_pointer;
using jsonschema::is_within;
using jsonschema::type_of;
using jsonschema::Validator;
using nlohmann::json;

// ---------------------------------------------------------------------------------------
// "Exactly one of" groups. One table drives both the conflict check and --set replacing
// an alternative; the schema states the same groups as oneOf-of-required (a test checks).

struct AlternativeGroup {
  std::string_view object;  // pointer of the object holding them; "*" matches one token
  std::vector<std::string_view> members;
};
const AlternativeGroup kAlternatives[] = {
    {"/excitation", {"acceleration_m_s2", "amplitude_m"}},
    {"/granules", {"count", "mass_kg", "fill_ratio", "packing_file"}},
    {"/granules", {"restitution", "damping_alpha"}},
    {"/materials/*", {"restitution", "damping_alpha"}},
};

bool matches(std::string_view pattern, const std::string& pointer) {
  const std::vector<std::string> want = pointer_tokens(std::string(pattern)),
                                 have = pointer_tokens(pointer);
  if (want.size() != have.size()) return false;
  for (std::size_t i = 0; i < want.size(); ++i) {
    if (want[i] != "*" && want[i] != have[i]) return false;
  }
  return true;
}

std::string members_text(const AlternativeGroup& group) {
  return join_words(std::vector<std::string>(group.members.begin(), group.members.end()), ", ");
}

// Calls f(pointer, object) for every object of `doc` at the group's location.
template <class F>
void for_each_group_object(const json& doc, const AlternativeGroup& group, F f) {
  const std::size_t star = group.object.find('*');
  const std::string prefix(
      group.object.substr(0, star == std::string_view::npos ? group.object.size() : star - 1));
  const json::json_pointer at(prefix);
  if (!doc.contains(at)) return;
  const json& container = doc.at(at);
  if (star == std::string_view::npos) {
    if (container.is_object()) f(prefix, container);
    return;
  }
  if (!container.is_object()) return;
  for (const auto& [name, object] : container.items()) {
    if (object.is_object()) f(child_pointer(prefix, name), object);
  }
}

// Removes from `object` (at `pointer`) the alternatives of `member`.
void remove_alternatives(json& object, const std::string& pointer, std::string_view member) {
  for (const AlternativeGroup& group : kAlternatives) {
    if (!matches(group.object, pointer)) continue;
    if (std::find(group.members.begin(), group.members.end(), member) == group.members.end()) {
      continue;
    }
    for (std::string_view other : group.members) {
      if (other != member) object.erase(std::string(other));
    }
  }
}

// ---------------------------------------------------------------------------------------
// Overrides

// The VALUE of `--set PATH=VALUE` (at `pointer`): a value that is not JSON is a bare word
// (auto, clip); what begins as an array, an object or a number must be JSON (1e400 and
// [[[...]]] are refused, not taken as words).
json parse_value(const std::string& text, const std::string& pointer, const std::string& source) {
  try {
    return read_json(text, "the value");
  } catch (const Error& e) {
    const std::size_t first = text.find_first_not_of(" \t\r\n");
    if (first != std::string::npos &&
        std::string_view("[{-0123456789").find(text[first]) != std::string_view::npos) {
      throw Error(pointer + e.pointer(), e.message() + " (from --set " + source + ")");
    }
    return json(text);
  }
}

}  // namespace

void check_alternatives(const json& doc) {
  for (const AlternativeGroup& group : kAlternatives) {
    for_each_group_object(doc, group, [&](const std::string& pointer, const json& object) {
      std::vector<std::string> given;
      for (std::string_view m : group.members) {
        if (object.contains(m)) given.emplace_back(m);
      }
      if (given.size() == 1) return;
      const std::string accepted = "exactly one of " + members_text(group);
      if (given.empty()) {
        throw Error(ErrorKind::refused, pointer, "gives none of " + members_text(group), accepted);
      }
      throw Error(ErrorKind::refused, pointer,
                  "gives " + join_words(given, " and ") + ", which are alternatives", accepted);
    });
  }
}

Override apply_override(json& doc, const Override& o, const SceneSchema& schema,
                        std::string_view kind) {
  const Validator& validator = schema.validator(kind);
  // A path that names no field of the scene: ErrorKind::unknown_path, so that a sweep
  // blames the axis's path rather than its values.
  const auto refuse = [&](const std::string& pointer, const std::string& what) {
    throw Error(ErrorKind::unknown_path, pointer, what,
                schema.accepted_at(kind, pointer) + "; from --set " + o.source);
  };
  if (validator.subschema_at(o.pointer) == nullptr) {
    refuse(o.pointer, "is not a field of a " + std::string(kind) + " scene");
  }
  const std::vector<std::string> tokens = pointer_tokens(o.pointer);
  if (tokens.empty()) refuse(o.pointer, "is the whole scene, which --set cannot replace");
  json* at = &doc;
  std::string pointer;
  Override written = o;
  bool created = false;
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    const std::string& token = tokens[i];
    const std::string next = child_pointer(pointer, token);
    const bool last = i + 1 == tokens.size();
    const json* location = validator.subschema_at(pointer);
    if (at->is_array() || (location != nullptr && type_of(*location) == "array")) {
      const std::size_t size = at->is_array() ? at->size() : 0;
      const std::size_t index = is_index(token) && token.size() < 10 ? std::stoul(token) : size;
      if (index >= size) {
        throw Error(ErrorKind::unknown_path, next,
                    "is not an entry of " + pointer + ", which has " + std::to_string(size),
                    (size == 0 ? "no index" : "an index from 0 to " + std::to_string(size - 1)) +
                        "; from --set " + o.source);
      }
      at = &(*at)[index];
    } else {
      if (at->is_null()) {
        *at = json::object();
        if (!created) written.pointer = pointer;
        created = true;
      }
      if (!at->is_object()) {
        refuse(pointer, "is not an object, so it has no field " + json_string(token));
      }
      if (last) remove_alternatives(*at, pointer, token);
      at = &(*at)[token];
    }
    pointer = next;
  }
  *at = o.value;
  return written;
}

std::string attribution(const std::vector<Override>& overrides, const std::string& pointer) {
  for (auto it = overrides.rbegin(); it != overrides.rend(); ++it) {
    if (is_within(pointer, it->pointer)) return "; from --set " + it->source;
  }
  return "";
}

std::string pointer_of_path(const std::string& path, const std::string& source) {
  if (!path.empty() && path.front() == '/') {
    pointer_tokens(path);  // throws on a malformed pointer
    return path;
  }
  std::string pointer;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = path.find('.', start);
    const std::string name =
        path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (name.empty()) {
      throw Error(ErrorKind::refused, "",
                  (source.empty() ? "the path " + echoed(path) : "--set " + echoed(source)) +
                      " has an empty name in its path",
                  "dotted field names, e.g. granules.mass_kg");
    }
    // Appended in place: a path of n parts costs O(n), not the O(n^2) of copying the
    // pointer at every part (32,000 parts took 3 s).
    pointer += child_pointer("", name);
    if (dot == std::string::npos) return pointer;
    start = dot + 1;
  }
}

Override parse_override(std::string_view assignment) {
  const std::size_t equals = assignment.find('=');
  const std::string path(assignment.substr(0, equals));
  if (equals == std::string_view::npos || path.empty()) {
    throw Error(ErrorKind::refused, "", "--set " + echoed(assignment) + " is not an assignment",
                "PATH=VALUE, e.g. granules.mass_kg=1.45");
  }
  Override o;
  o.source = echoed(assignment);
  o.pointer = pointer_of_path(path, o.source);
  o.value = parse_value(std::string(assignment.substr(equals + 1)), o.pointer, o.source);
  return o;
}

Override make_override(std::string_view path, json value, std::string source) {
  Override o;
  o.source = echoed(source);
  o.pointer = pointer_of_path(std::string(path), o.source);
  o.value = std::move(value);
  return o;
}

}  // namespace granudamp::io
