#pragma once
// Scene files: JSON text -> (overrides) -> schema check -> granudamp::Scene, and a Scene
// back to its canonical JSON. The schema is schemas/scene.schema.json, read from the
// directory GRANUDAMP_SCHEMA_DIR (compile definition; the environment variable of the same
// name overrides it). Every problem is a granudamp::Error whose pointer names the scene
// field and whose message says what would be accepted.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/scene.hpp"

namespace granudamp::io {

// The largest numerics.seed (and optimisation seed), 2^53 - 1: seeds are stored and
// compared as JSON numbers, which SQLite and most clients hold as doubles, exact to 2^53.
inline constexpr std::uint64_t kMaxSeed = (std::uint64_t{1} << 53) - 1;

// One `--set PATH=VALUE`. PATH is dotted (granules.mass_kg, particles.0.diameter_m) or a
// JSON pointer (/materials/steel.1/friction). VALUE is JSON; a bare word that is not JSON
// (auto, clip) is taken as a string.
struct Override {
  std::string pointer;   // "/granules/mass_kg"
  nlohmann::json value;  // 1.45, parsed once when the override is made
  std::string source;    // as written, for messages: "granules.mass_kg=1.45" (echoed)
};
// Throws Error("", ...) if `assignment` has no '=' or an empty path, and an Error at the
// path if VALUE begins as JSON (an array, an object or a number) but is not.
Override parse_override(std::string_view assignment);
// PATH (dotted or a JSON pointer) set to a JSON value already parsed (a sweep's "set"
// entry, an axis value); `source` is what messages call it (PATH=VALUE).
Override make_override(std::string_view path, nlohmann::json value, std::string source);
// PATH, dotted (granules.mass_kg) or a JSON pointer, as a JSON pointer; Error("", ...) for
// a malformed pointer or an empty name. `source` is what messages call the path's origin
// (the --set PATH=VALUE it came from); "" names the path itself.
std::string pointer_of_path(const std::string& path, const std::string& source = "");

// A scene file or text read and parsed once, to be loaded with many sets of overrides
// (every job of a sweep) without reading or parsing it again. Copies share the document.
class SceneDocument {
 public:
  SceneDocument() = default;
  // Reads `file`; a relative granules.packing_file is made relative to its directory.
  static SceneDocument read(const std::filesystem::path& file);
  // JSON text; `origin` names it in messages. A granules.packing_file is kept as written
  // and not checked.
  static SceneDocument parse(std::string_view json_text, std::string_view origin = "scene");
  // A document already parsed (a description's inline scene); relative files kept as written.
  static SceneDocument of(nlohmann::json document);
  // The document with `overrides` applied in order, checked and read: the validated scene.
  Scene load(const std::vector<Override>& overrides = {}) const;
  // The document as read (no overrides, no defaults filled); null when default-made.
  const nlohmann::json& document() const;

 private:
  std::shared_ptr<const nlohmann::json> document_;
  std::optional<std::filesystem::path> base_dir_;
};

// Reads `file`, applies `overrides` in order and returns the validated scene. A relative
// granules.packing_file is made relative to the file's directory.
Scene load_scene(const std::filesystem::path& file, const std::vector<Override>& overrides = {});

// The same from JSON text; `origin` names the text in messages (a file name). A
// granules.packing_file is kept as written and not checked.
Scene parse_scene(std::string_view json_text, const std::vector<Override>& overrides = {},
                  std::string_view origin = "scene");

// The scene as JSON with every field present (defaults filled), alternatives as given,
// "description" dropped. parse_scene(canonical_scene_json(s)) reproduces s.
nlohmann::json scene_to_json(const Scene& scene);
// scene_to_json, dumped compactly with sorted keys: the same scene always gives the same
// bytes, whatever the key order or the defaults left out of the file it came from.
std::string canonical_scene_json(const Scene& scene);

}  // namespace granudamp::io
