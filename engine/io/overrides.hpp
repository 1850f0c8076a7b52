#pragma once
// `--set PATH=VALUE` applied to a scene document, and the "exactly one of" groups of
// fields (alternatives) that setting one of them replaces. Internal to engine/io: the
// scene loader's first steps; parse_override and make_override are in scene_json.hpp.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "engine/error.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/io/scene_schema.hpp"

namespace granudamp::io {

// Refuses a document where an "exactly one of" group has none or several members given.
void check_alternatives(const nlohmann::json& doc);

// Sets `o` in `doc`, creating missing objects on the way and dropping the alternatives of
// the field it sets. Returns `o` with the pointer of what it wrote: the outermost object
// it created, or else o.pointer. A path the `kind` scene does not have is
// ErrorKind::unknown_path, so that a sweep blames the axis's path rather than its values.
Override apply_override(nlohmann::json& doc, const Override& o, const SceneSchema& schema,
                        std::string_view kind);

// "; from --set X" for the --set that wrote the value at `pointer` (the last one that
// did), or "".
std::string attribution(const std::vector<Override>& overrides, const std::string& pointer);

// Runs f; an Error it throws comes back with the --set that caused it named in its first
// field's `accepted` (or after its message where it accepts nothing in particular).
template <class F>
auto naming_overrides(const std::vector<Override>& overrides, F f) {
  try {
    return f();
  } catch (const Error& e) {
    const std::string named = attribution(overrides, e.pointer());
    if (named.empty()) throw;
    std::vector<ErrorField> fields = e.fields();
    ErrorField& first = fields.front();
    if (!first.accepted.empty()) {
      first.accepted += named;
    } else {
      first.message += " (" + named.substr(2) + ")";
    }
    throw Error(e.kind(), std::move(fields));
  }
}

}  // namespace granudamp::io
