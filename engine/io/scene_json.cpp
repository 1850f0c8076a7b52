#include "engine/io/scene_json.hpp"

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "engine/accuracy_plan.hpp"
#include "engine/error.hpp"
#include "engine/io/files.hpp"
#include "engine/io/json_fields.hpp"
#include "engine/io/json_text.hpp"
#include "jsonschema/validator.hpp"

namespace granudamp::io {
namespace {

using jsonschema::Validator;
using nlohmann::json;

// ---------------------------------------------------------------------------------------
// JSON pointers (RFC 6901): nlohmann's json_pointer, in the two shapes the loader uses.

// `pointer` extended by the field or index `name`, escaped as RFC 6901 asks.
std::string child(const std::string& pointer, const std::string& name) {
  return (json::json_pointer(pointer) / name).to_string();
}

// The unescaped reference tokens of a pointer, outermost first ("" has none). Throws
// Error on a string that is not a JSON pointer.
std::vector<std::string> split_pointer(const std::string& pointer) {
  json::json_pointer rest;
  try {
    rest = json::json_pointer(pointer);
  } catch (const json::exception&) {
    throw Error(pointer,
                "is not a JSON pointer (accepted: \"/section/field\", ~0 for '~', ~1 for '/')");
  }
  std::vector<std::string> tokens;
  for (; !rest.empty(); rest.pop_back()) tokens.insert(tokens.begin(), rest.back());
  return tokens;
}

// True when `pointer` is `prefix` or lies inside it.
bool is_within(std::string_view pointer, std::string_view prefix) {
  return pointer.starts_with(prefix) &&
         (pointer.size() == prefix.size() || pointer[prefix.size()] == '/');
}

std::string_view parent_of(std::string_view pointer) {
  return pointer.substr(0, pointer.rfind('/') == std::string_view::npos ? 0 : pointer.rfind('/'));
}

bool is_index(std::string_view token) {
  return !token.empty() &&
         std::all_of(token.begin(), token.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// ---------------------------------------------------------------------------------------
// What a location accepts, in words, for error messages.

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
  std::vector<std::string> tokens = split_pointer(pointer);
  for (auto it = tokens.rbegin(); it != tokens.rend(); ++it) {
    if (is_index(*it)) continue;
    for (const SuffixUnit& u : kUnits) {
      if (std::string_view(*it).ends_with(u.suffix)) return u.unit;
    }
    return "";
  }
  return "";
}

std::string join(const std::vector<std::string>& words, std::string_view separator) {
  std::string out;
  for (const std::string& w : words) {
    if (!out.empty()) out += separator;
    out += w;
  }
  return out;
}

std::string json_string(std::string_view word) {
  return json(std::string(word)).dump();
}

// The "type" keyword when it names one type; "" otherwise.
std::string type_of(const json& schema) {
  const auto type = schema.is_object() ? schema.find("type") : schema.end();
  return schema.is_object() && type != schema.end() && type->is_string() ? type->get<std::string>()
                                                                         : "";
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

// ---------------------------------------------------------------------------------------
// The schema, loaded once per directory.

class SceneSchema {
 public:
  explicit SceneSchema(json root)
      : root_(std::move(root)), damper_(for_kind("damper")), particles_(for_kind("particles")) {}

  const json& root() const { return root_; }
  // The kind's validator: the same definitions, rooted at "#/definitions/<kind>", so that
  // subschema_at finds the fields of that kind.
  const Validator& validator(std::string_view kind) const {
    return kind == "damper" ? damper_ : particles_;
  }

  // What `pointer` of a `kind` scene accepts, with its unit; for a location the schema
  // does not have, what its nearest ancestor that the schema has accepts.
  std::string accepted_at(std::string_view kind, const std::string& pointer) const {
    const Validator& v = validator(kind);
    const auto with_unit = [&](std::string what, const std::string& at) {
      const std::string_view unit = unit_at(at);
      return unit.empty() ? what : what + ", " + std::string(unit);
    };
    if (const json* schema = v.subschema_at(pointer)) {
      return with_unit(describe(*schema, root_), pointer);
    }
    std::string ancestor = pointer;
    const json* schema = nullptr;
    while (schema == nullptr && !ancestor.empty()) {
      ancestor = parent_of(ancestor);
      schema = v.subschema_at(ancestor);
    }
    if (schema == nullptr) return "a field the schema defines";
    const std::string where = ancestor.empty() ? "the top level" : ancestor;
    const json& resolved = resolve_ref(*schema, root_);
    if (type_of(resolved) == "object" && resolved.contains("properties")) {
      std::vector<std::string> names;
      for (const auto& [name, _] : resolved["properties"].items()) names.push_back(name);
      return "a field of " + where + ": " + join(names, ", ");
    }
    return with_unit("nothing inside " + where + ", which is " + describe(resolved, root_),
                     ancestor);
  }

 private:
  Validator for_kind(const std::string& kind) const {
    return Validator(
        json{{"$ref", "#/definitions/" + kind}, {"definitions", root_.at("definitions")}});
  }

  json root_;
  Validator damper_, particles_;
};

const SceneSchema& scene_schema() {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<const SceneSchema>> loaded;
  const std::string dir = schema_dir();
  const std::lock_guard lock(mutex);
  auto& schema = loaded[dir];
  if (!schema) {
    const std::filesystem::path file = std::filesystem::path(dir) / "scene.schema.json";
    try {
      schema = std::make_unique<const SceneSchema>(json::parse(read_text(file, "scene schema")));
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {
      throw Error("", "scene schema " + file.string() + " is unusable: " + e.what() +
                          " (set GRANUDAMP_SCHEMA_DIR to the directory of scene.schema.json)");
    }
  }
  return *schema;
}

// ---------------------------------------------------------------------------------------
// JSON text

// The one reader (json_text.hpp): a repeated key, too deep a nesting and a number beyond
// a double are refused with their pointer, malformed text with its line and column.
json parse_json(std::string_view text, std::string_view origin) {
  return read_json(text, origin);
}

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
  const std::vector<std::string> want = split_pointer(std::string(pattern)),
                                 have = split_pointer(pointer);
  if (want.size() != have.size()) return false;
  for (std::size_t i = 0; i < want.size(); ++i) {
    if (want[i] != "*" && want[i] != have[i]) return false;
  }
  return true;
}

std::string members_text(const AlternativeGroup& group) {
  return join(std::vector<std::string>(group.members.begin(), group.members.end()), ", ");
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
    if (object.is_object()) f(child(prefix, name), object);
  }
}

void check_alternatives(const json& doc) {
  for (const AlternativeGroup& group : kAlternatives) {
    for_each_group_object(doc, group, [&](const std::string& pointer, const json& object) {
      std::vector<std::string> given;
      for (std::string_view m : group.members) {
        if (object.contains(m)) given.emplace_back(m);
      }
      if (given.size() == 1) return;
      const std::string accepted = " (accepted: exactly one of " + members_text(group) + ")";
      if (given.empty()) throw Error(pointer, "gives none of " + members_text(group) + accepted);
      throw Error(pointer, "gives " + join(given, " and ") + ", which are alternatives" + accepted);
    });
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

// A value that is not JSON is a bare word (auto, clip); what begins as an array, an
// object or a number must be JSON (1e400 and [[[...]]] are refused, not taken as words).
json parse_value(const Override& o) {
  const std::string& text = o.value_text;
  try {
    return read_json(text, "the value");
  } catch (const Error& e) {
    const std::size_t first = text.find_first_not_of(" \t\r\n");
    if (first != std::string::npos &&
        std::string_view("[{-0123456789").find(text[first]) != std::string_view::npos) {
      throw Error(o.pointer + e.pointer(), e.message() + " (from --set " + o.source + ")");
    }
    return json(text);
  }
}

// Sets `o` in `doc`, creating missing objects on the way and dropping the alternatives of
// the field it sets. Returns `o` with the pointer of what it wrote: the outermost object
// it created, or else o.pointer.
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
  const std::vector<std::string> tokens = split_pointer(o.pointer);
  if (tokens.empty()) refuse(o.pointer, "is the whole scene, which --set cannot replace");
  json* at = &doc;
  std::string pointer;
  Override written = o;
  bool created = false;
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    const std::string& token = tokens[i];
    const std::string next = child(pointer, token);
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
  *at = parse_value(o);
  return written;
}

// "; from --set X" for the --set that wrote the value at `pointer` (the last one that
// did), or "".
std::string attribution(const std::vector<Override>& overrides, const std::string& pointer) {
  for (auto it = overrides.rbegin(); it != overrides.rend(); ++it) {
    if (is_within(pointer, it->pointer)) return "; from --set " + it->source;
  }
  return "";
}

// Runs f; an Error it throws comes back with the --set that caused it named inside its
// "(accepted: ...)" clause.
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
    } else if (first.message.ends_with(")") &&
               first.message.find(" (accepted: ") != std::string::npos) {
      // A loader message that spells its accepted values itself (the older form).
      first.message.insert(first.message.size() - 1, named);
    } else {
      first.message += " (" + named.substr(2) + ")";
    }
    throw Error(e.kind(), std::move(fields));
  }
}

// ---------------------------------------------------------------------------------------
// Struct <-> JSON: one field list per struct, read by FieldReader and written by
// FieldWriter, so that the two directions cannot disagree.

template <class E>
struct Named {
  E value;
  std::string_view name;
};
constexpr Named<LinkModel> kLinkModels[] = {{LinkModel::base_excited, "base-excited"},
                                            {LinkModel::two_isolator, "two-isolator"},
                                            {LinkModel::prescribed, "prescribed"}};
constexpr Named<IntegratorKind> kIntegrators[] = {
    {IntegratorKind::symplectic_euler, "symplectic-euler"},
    {IntegratorKind::velocity_verlet, "velocity-verlet"}};
constexpr Named<NormalTension> kNormalTensions[] = {{NormalTension::allow, "allow"},
                                                    {NormalTension::clip, "clip"}};
constexpr Named<PackingMethod> kPackingMethods[] = {{PackingMethod::lattice, "lattice"},
                                                    {PackingMethod::random, "random"},
                                                    {PackingMethod::poured, "poured"}};

template <class S, class T>
concept Is = std::same_as<std::remove_const_t<S>, T>;

template <Is<LinkSpec> S, class V>
void visit_fields(S& s, V& v) {
  v("length_m", s.length_m);
  v("inner_diameter_m", s.inner_diameter_m);
  v("mass_kg", s.mass_kg);
  v("stiffness_N_per_m", s.stiffness_N_per_m);
  v("damping_Ns_per_m", s.damping_Ns_per_m);
  v("model", s.model, kLinkModels);
}

template <Is<ExcitationSpec> S, class V>
void visit_fields(S& s, V& v) {
  v("frequency_Hz", s.frequency_Hz);
  v("acceleration_m_s2", s.acceleration_m_s2);
  v("amplitude_m", s.amplitude_m);
}

// The granules' material sits flat in the granules object; friction is mu2.
template <Is<GranulesSpec> S, class V>
void visit_fields(S& s, V& v) {
  v("count", s.count);
  v("mass_kg", s.mass_kg);
  v("fill_ratio", s.fill_ratio);
  v.optional_text("packing_file", s.packing_file);
  v("packing", s.packing, kPackingMethods);
  v("diameter_m", s.diameter_m);
  v("density_kg_m3", s.material.density_kg_m3);
  v("youngs_modulus_Pa", s.material.youngs_modulus_Pa);
  v("poisson_ratio", s.material.poisson_ratio);
  v("restitution", s.material.restitution);
  v("damping_alpha", s.material.damping_alpha);
  v("friction_granule", s.material.friction);
  v("friction_wall", s.friction_wall);
  v("rolling_friction", s.material.rolling_friction);
}

template <Is<WallSpec> S, class V>
void visit_fields(S& s, V& v) {
  v("youngs_modulus_Pa", s.youngs_modulus_Pa);
  v("poisson_ratio", s.poisson_ratio);
  v("restitution", s.restitution);
}

template <Is<Effects> S, class V>
void visit_fields(S& s, V& v) {
  v("gravity", s.gravity);
  v("friction", s.friction);
  v("rotation", s.rotation);
  v("rolling_resistance", s.rolling_resistance);
}

template <Is<Numerics> S, class V>
void visit_fields(S& s, V& v) {
  v.number_or_auto("time_step_s", s.time_step_s);
  v("allow_unstable_time_step", s.allow_unstable_time_step);
  v("integrator", s.integrator, kIntegrators);
  v("duration_s", s.duration_s);
  v("seed", s.seed);
  v("settle_max_s", s.settle_max_s);
  v("settle_kinetic_energy_J", s.settle_kinetic_energy_J);
  v("steady_state_cycles", s.steady_state_cycles);
  v("steady_state_tolerance", s.steady_state_tolerance);
  v("max_overlap_fraction", s.max_overlap_fraction);
  v("skin_fraction", s.skin_fraction);
  v.number_or_auto("expected_max_speed_m_s", s.expected_max_speed_m_s);
  v("accuracy_dB", s.accuracy_dB);
}

template <Is<ContactOptions> S, class V>
void visit_fields(S& s, V& v) {
  v("normal_tension", s.normal_tension, kNormalTensions);
}

template <Is<Output> S, class V>
void visit_fields(S& s, V& v) {
  v("sample_interval_s", s.sample_interval_s);
}

template <Is<Material> S, class V>
void visit_fields(S& s, V& v) {
  v("youngs_modulus_Pa", s.youngs_modulus_Pa);
  v("poisson_ratio", s.poisson_ratio);
  v("density_kg_m3", s.density_kg_m3);
  v("restitution", s.restitution);
  v("damping_alpha", s.damping_alpha);
  v("friction", s.friction);
  v("rolling_friction", s.rolling_friction);
}

template <Is<ParticleSpec> S, class V>
void visit_fields(S& s, V& v) {
  v("material", s.material);
  v("diameter_m", s.diameter_m);
  v("position_m", s.position_m);
  v("velocity_m_s", s.velocity_m_s);
  v("angular_velocity_rad_s", s.angular_velocity_rad_s);
}

template <Is<PlaneWallSpec> S, class V>
void visit_fields(S& s, V& v) {
  v.constant("type", "plane");
  v("point_m", s.point_m);
  v("normal", s.normal);
  v("material", s.material);
}

template <Is<PairSpec> S, class V>
void visit_fields(S& s, V& v) {
  v("a", s.a);
  v("b", s.b);
  v("restitution", s.restitution);
  v("friction", s.friction);
  v("rolling_friction", s.rolling_friction);
}

template <Is<DamperScene> S, class V>
void visit_fields(S& s, V& v) {
  v.constant("kind", "damper");
  v("link", s.link);
  v("excitation", s.excitation);
  v("granules", s.granules);
  v("wall", s.wall);
  v("effects", s.effects);
  v("numerics", s.numerics);
  v("contact", s.contact);
  v("output", s.output);
}

template <Is<ParticleScene> S, class V>
void visit_fields(S& s, V& v) {
  v.constant("kind", "particles");
  v("materials", s.materials);
  v("particles", s.particles);
  v("walls", s.walls);
  v("pairs", s.pairs);
  v("effects", s.effects);
  v("numerics", s.numerics);
  v("contact", s.contact);
  v("output", s.output);
}

// Reads the fields of one object (at `pointer`) of a validated scene; absent fields keep
// their value. Integers go through checked_integer: the schema's "integer" admits 1e300.
class FieldReader {
 public:
  FieldReader(const json& object, std::string pointer)
      : object_(object), pointer_(std::move(pointer)) {}

  template <class T>
  void operator()(const char* name, T& out) const {
    if (const json* value = find(name)) read(*value, child(pointer_, name), out);
  }
  template <class E, std::size_t N>
  void operator()(const char* name, E& out, const Named<E> (&names)[N]) const {
    const json* value = find(name);
    if (value == nullptr) return;
    for (const Named<E>& n : names) {
      if (n.name == value->get<std::string>()) out = n.value;
    }
  }
  void optional_text(const char* name, std::string& out) const { (*this)(name, out); }
  void number_or_auto(const char* name, std::optional<double>& out) const {
    if (const json* value = find(name)) {
      out = value->is_string() ? std::nullopt : std::optional(value->get<double>());
    }
  }
  void constant(const char*, const char*) const {}

  template <class S>
  static void object_into(const json& object, S& s, const std::string& pointer = "") {
    FieldReader reader(object, pointer);
    visit_fields(s, reader);
  }

 private:
  const json* find(const char* name) const {
    const auto it = object_.find(name);
    return it == object_.end() ? nullptr : &*it;
  }
  static void read(const json& value, const std::string&, Vec3& out) {
    out = Vec3(value.at(0).get<double>(), value.at(1).get<double>(), value.at(2).get<double>());
  }
  template <class T>
  static void read(const json& value, const std::string& at, std::optional<T>& out) {
    T inner{};
    read(value, at, inner);
    out = inner;
  }
  template <class T>
  static void read(const json& value, const std::string& at, std::vector<T>& out) {
    out.clear();
    for (std::size_t i = 0; i < value.size(); ++i) {
      read(value[i], child(at, std::to_string(i)), out.emplace_back());
    }
  }
  template <class T>
  static void read(const json& value, const std::string& at, std::map<std::string, T>& out) {
    out.clear();
    for (const auto& [name, element] : value.items()) read(element, child(at, name), out[name]);
  }
  template <class T>
  static void read(const json& value, const std::string& at, T& out) {
    if constexpr (std::is_same_v<T, bool> || std::is_floating_point_v<T> ||
                  std::is_same_v<T, std::string>) {
      out = value.get<T>();
    } else if constexpr (std::is_integral_v<T> && std::is_unsigned_v<T>) {
      out = static_cast<T>(checked_unsigned(value, at, std::numeric_limits<T>::max()));
    } else if constexpr (std::is_integral_v<T>) {
      out = static_cast<T>(
          checked_integer(value, at, std::numeric_limits<T>::min(), std::numeric_limits<T>::max()));
    } else {
      object_into(value, out, at);
    }
  }
  const json& object_;
  std::string pointer_;
};

// Writes every field of a struct; optionals only when set.
class FieldWriter {
 public:
  explicit FieldWriter(json& object) : object_(object) {}

  template <class T>
  void operator()(const char* name, const T& value) {
    if (auto written = write(value)) object_[name] = std::move(*written);
  }
  template <class E, std::size_t N>
  void operator()(const char* name, E value, const Named<E> (&names)[N]) {
    for (const Named<E>& n : names) {
      if (n.value == value) object_[name] = std::string(n.name);
    }
  }
  void optional_text(const char* name, const std::string& value) {
    if (!value.empty()) object_[name] = value;
  }
  void number_or_auto(const char* name, const std::optional<double>& value) {
    object_[name] = value ? json(*value) : json("auto");
  }
  void constant(const char* name, const char* value) { object_[name] = value; }

  template <class T>
  static json object_of(const T& s) {
    json object = json::object();
    FieldWriter writer(object);
    visit_fields(s, writer);
    return object;
  }

 private:
  static std::optional<json> write(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
  template <class T>
  static std::optional<json> write(const std::optional<T>& value) {
    if (!value) return std::nullopt;
    return write(*value);
  }
  template <class T>
  static std::optional<json> write(const std::vector<T>& values) {
    json array = json::array();
    for (const T& v : values) array.push_back(*write(v));
    return array;
  }
  template <class T>
  static std::optional<json> write(const std::map<std::string, T>& values) {
    json object = json::object();
    for (const auto& [name, v] : values) object[name] = *write(v);
    return object;
  }
  template <class T>
  static std::optional<json> write(const T& value) {
    if constexpr (std::is_arithmetic_v<T> || std::is_same_v<T, std::string>) {
      return json(value);
    } else {
      return object_of(value);
    }
  }
  json& object_;
};

// ---------------------------------------------------------------------------------------
// Checks the schema cannot express

std::string known_materials(const ParticleScene& s) {
  std::vector<std::string> names;
  for (const auto& [name, _] : s.materials) names.push_back(json_string(name));
  return names.empty() ? "none defined" : "one of " + join(names, ", ");
}

void require_material(const ParticleScene& s, const std::string& name, const std::string& pointer) {
  if (!s.materials.contains(name)) {
    throw Error(pointer, "names the unknown material " + json_string(name) +
                             " (accepted: a key of /materials: " + known_materials(s) + ")");
  }
}

void check_references(ParticleScene& s) {
  for (std::size_t i = 0; i < s.particles.size(); ++i) {
    require_material(s, s.particles[i].material, "/particles/" + std::to_string(i) + "/material");
  }
  for (std::size_t i = 0; i < s.walls.size(); ++i) {
    const std::string at = "/walls/" + std::to_string(i);
    require_material(s, s.walls[i].material, at + "/material");
    Vec3& normal = s.walls[i].normal;
    const double length2 = normal.squaredNorm();
    if (!(length2 > 0) || !std::isfinite(length2)) {
      throw Error(at + "/normal",
                  "has no direction (accepted: a vector of non-zero, finite length)");
    }
    // A normal that is already of unit length is kept bit for bit, so that loading the
    // canonical JSON again gives the same bytes.
    if (std::abs(length2 - 1) > 4 * std::numeric_limits<double>::epsilon()) {
      normal /= std::sqrt(length2);
    }
  }
  std::map<std::pair<std::string, std::string>, std::size_t> seen;
  for (std::size_t i = 0; i < s.pairs.size(); ++i) {
    const PairSpec& pair = s.pairs[i];
    const std::string at = "/pairs/" + std::to_string(i);
    require_material(s, pair.a, at + "/a");
    require_material(s, pair.b, at + "/b");
    const auto key = std::minmax(pair.a, pair.b);
    if (auto [it, inserted] = seen.emplace(key, i); !inserted) {
      throw Error(at, "repeats the materials of /pairs/" + std::to_string(it->second) +
                          " (accepted: one entry per pair of materials, in either order)");
    }
  }
}

// ---------------------------------------------------------------------------------------
// The pipeline

// Table 1 of the paper: lead granules. The restitution / damping_alpha choice is the
// scene's to make (docs/model.md "Contacts"), so neither has a default.
constexpr Material kTable1Lead{.youngs_modulus_Pa = 14.0e9,
                               .poisson_ratio = 0.39,
                               .density_kg_m3 = 11.4e3,
                               .restitution = std::nullopt,
                               .damping_alpha = std::nullopt,
                               .friction = 0.3,
                               .rolling_friction = 0.0};

std::string kind_of(const json& doc, const SceneSchema& schema) {
  const std::string accepted =
      " (accepted: " +
      describe(schema.root().at(json::json_pointer("/properties/kind")), schema.root()) + ")";
  if (!doc.is_object()) {
    throw Error("", "the scene is a JSON " + std::string(doc.type_name()) +
                        " (accepted: a JSON object with a \"kind\")");
  }
  const auto kind = doc.find("kind");
  if (kind == doc.end()) throw Error("/kind", "is missing" + accepted);
  if (*kind != "damper" && *kind != "particles") {
    throw Error("/kind", kind->dump() + " is not a scene kind" + accepted);
  }
  return kind->get<std::string>();
}

[[noreturn]] void throw_violations(std::vector<jsonschema::Violation> violations,
                                   const SceneSchema& schema, std::string_view kind,
                                   const std::vector<Override>& overrides) {
  // The deepest pointer is the most specific complaint; it leads.
  std::stable_sort(violations.begin(), violations.end(), [](const auto& a, const auto& b) {
    return std::count(a.pointer.begin(), a.pointer.end(), '/') >
           std::count(b.pointer.begin(), b.pointer.end(), '/');
  });
  // One line per location: its complaints, then once what it accepts.
  std::vector<std::pair<std::string, std::string>> lines;
  for (const jsonschema::Violation& v : violations) {
    const auto same = std::find_if(lines.begin(), lines.end(),
                                   [&](const auto& line) { return line.first == v.pointer; });
    if (same == lines.end()) {
      lines.emplace_back(v.pointer, v.message);
    } else {
      same->second += "; " + v.message;
    }
  }
  std::vector<ErrorField> fields;
  for (const auto& [pointer, complaints] : lines) {
    // Where the validator already said what is accepted, only the --set is added.
    const std::string named = attribution(overrides, pointer);
    if (complaints.find("accepted: ") != std::string::npos) {
      fields.push_back(
          {pointer, complaints + (named.empty() ? "" : " (" + named.substr(2) + ")"), ""});
    } else {
      fields.push_back({pointer, complaints, schema.accepted_at(kind, pointer) + named});
    }
  }
  throw Error(ErrorKind::refused, std::move(fields));
}

// A relative packing file is relative to the scene file's directory; it must exist
// before anything runs.
void resolve_packing_file(std::string& packing_file, const std::filesystem::path& base_dir) {
  if (packing_file.empty()) return;
  std::filesystem::path path(packing_file);
  if (path.is_relative()) path = (base_dir / path).lexically_normal();
  if (!std::filesystem::is_regular_file(path)) {
    throw Error("/granules/packing_file", path.string() + " is not a file (accepted: a readable " +
                                              "file, relative to the scene file's directory)");
  }
  packing_file = path.string();
}

// The whole load: text -> overrides -> alternatives -> schema -> structs -> cross-checks.
Scene parse_with_base(std::string_view text, const std::vector<Override>& overrides,
                      std::string_view origin, const std::filesystem::path* base_dir) {
  const SceneSchema& schema = scene_schema();
  json doc = parse_json(text, origin);
  const std::string kind = kind_of(doc, schema);
  std::vector<Override> written;
  for (const Override& o : overrides) written.push_back(apply_override(doc, o, schema, kind));
  naming_overrides(written, [&] { check_alternatives(doc); });
  if (auto violations = schema.validator(kind).validate(doc); !violations.empty()) {
    throw_violations(std::move(violations), schema, kind, written);
  }
  return naming_overrides(written, [&]() -> Scene {
    if (kind == "damper") {
      DamperScene scene;
      scene.granules.material = kTable1Lead;
      FieldReader::object_into(doc, scene);
      if (base_dir != nullptr) resolve_packing_file(scene.granules.packing_file, *base_dir);
      apply_accuracy_plan(scene);
      return scene;
    }
    ParticleScene scene;
    FieldReader::object_into(doc, scene);
    if (scene.numerics.accuracy_dB) {
      throw Error("/numerics/accuracy_dB",
                  "the accuracy planner is for damper scenes (accepted: leave it out of a "
                  "particle scene and give numerics.time_step_s and duration_s)");
    }
    check_references(scene);
    return scene;
  });
}

}  // namespace

Override parse_override(std::string_view assignment) {
  const std::size_t equals = assignment.find('=');
  const std::string path(assignment.substr(0, equals));
  if (equals == std::string_view::npos || path.empty()) {
    throw Error("", "--set " + std::string(assignment) +
                        " is not an assignment (accepted: PATH=VALUE, e.g. granules.mass_kg=1.45)");
  }
  Override o{"", std::string(assignment.substr(equals + 1)), std::string(assignment)};
  if (path.front() == '/') {
    split_pointer(path);  // throws on a malformed pointer
    o.pointer = path;
    return o;
  }
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = path.find('.', start);
    const std::string name =
        path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (name.empty()) {
      throw Error("", "--set " + o.source + " has an empty name in its path (accepted: dotted " +
                          "field names, e.g. granules.mass_kg)");
    }
    o.pointer = child(o.pointer, name);
    if (dot == std::string::npos) return o;
    start = dot + 1;
  }
}

Scene load_scene(const std::filesystem::path& file, const std::vector<Override>& overrides) {
  const std::filesystem::path base = file.parent_path().empty() ? "." : file.parent_path();
  return parse_with_base(read_text(file, "scene file"), overrides, file.string(), &base);
}

Scene parse_scene(std::string_view json_text, const std::vector<Override>& overrides,
                  std::string_view origin) {
  return parse_with_base(json_text, overrides, origin, nullptr);
}

nlohmann::json effects_to_json(const Effects& effects) {
  return FieldWriter::object_of(effects);
}

nlohmann::json scene_to_json(const Scene& scene) {
  return std::visit([](const auto& s) { return FieldWriter::object_of(s); }, scene);
}

std::string canonical_scene_json(const Scene& scene) {
  return scene_to_json(scene).dump();
}

}  // namespace granudamp::io
