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
#include "engine/io/overrides.hpp"
#include "engine/io/scene_schema.hpp"
#include "jsonschema/describe.hpp"
#include "jsonschema/pointer.hpp"
#include "jsonschema/validator.hpp"

namespace granudamp::io {
namespace {

using jsonschema::describe;
using nlohmann::json;

using jsonschema::child_pointer;

// ---------------------------------------------------------------------------------------
// JSON text

// The one reader (json_text.hpp): a repeated key, too deep a nesting and a number beyond
// a double are refused with their pointer, malformed text with its line and column.
json parse_json(std::string_view text, std::string_view origin) {
  return read_json(text, origin);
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
                                                    {PackingMethod::poured, "poured"},
                                                    {PackingMethod::pressed, "pressed"}};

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
  v("end_cap_preload_N", s.end_cap_preload_N);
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

template <Is<StopRule> S, class V>
void visit_fields(S& s, V& v) {
  v.constant("rule", "steady");
  v("tolerance_dB", s.tolerance_dB);
  v("window_cycles", s.window_cycles);
  v("min_duration_s", s.min_duration_s);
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
  v("stop", s.stop);
}

template <Is<ContactOptions> S, class V>
void visit_fields(S& s, V& v) {
  v("normal_tension", s.normal_tension, kNormalTensions);
  v("normal_law", s.normal_law);
  v("normal_stiffness_N_per_m", s.normal_stiffness_N_per_m);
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
    if (const json* value = find(name)) read(*value, child_pointer(pointer_, name), out);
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
      read(value[i], child_pointer(at, i), out.emplace_back());
    }
  }
  template <class T>
  static void read(const json& value, const std::string& at, std::map<std::string, T>& out) {
    out.clear();
    for (const auto& [name, element] : value.items())
      read(element, child_pointer(at, name), out[name]);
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
  return names.empty() ? "none defined" : "one of " + join_words(names, ", ");
}

void require_material(const ParticleScene& s, const std::string& name, const std::string& pointer) {
  if (!s.materials.contains(name)) {
    throw Error(ErrorKind::refused, pointer, "names the unknown material " + json_string(name),
                "a key of /materials: " + known_materials(s));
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
      throw Error(ErrorKind::refused, at + "/normal", "has no direction",
                  "a vector of non-zero, finite length");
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
      throw Error(ErrorKind::refused, at,
                  "repeats the materials of /pairs/" + std::to_string(it->second),
                  "one entry per pair of materials, in either order");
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
      describe(schema.root().at(json::json_pointer("/properties/kind")), schema.root());
  if (!doc.is_object()) {
    throw Error(ErrorKind::refused, "", "the scene is a JSON " + std::string(doc.type_name()),
                "a JSON object with a \"kind\"");
  }
  const auto kind = doc.find("kind");
  if (kind == doc.end()) throw Error(ErrorKind::refused, "/kind", "is missing", accepted);
  if (*kind != "damper" && *kind != "particles") {
    throw Error(ErrorKind::refused, "/kind", echoed_json(*kind) + " is not a scene kind", accepted);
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
  // One field per location: its complaints, then once what it accepts: what the validator
  // listed there (the fields of a closed object), else what the scene schema says of it.
  std::vector<ErrorField> fields;
  for (const jsonschema::Violation& v : violations) {
    const auto same = std::find_if(fields.begin(), fields.end(),
                                   [&](const ErrorField& f) { return f.pointer == v.pointer; });
    if (same == fields.end()) {
      fields.push_back({v.pointer, v.message, v.accepted});
    } else {
      same->message += "; " + v.message;
      if (same->accepted.empty()) same->accepted = v.accepted;
    }
  }
  for (ErrorField& field : fields) {
    if (field.accepted.empty()) field.accepted = schema.accepted_at(kind, field.pointer);
    const std::string named = attribution(overrides, field.pointer);  // "; from --set ..."
    if (!named.empty())
      field.accepted = field.accepted.empty() ? named.substr(2) : field.accepted + named;
  }
  throw Error(ErrorKind::refused, std::move(fields));
}

// A relative packing file is relative to the scene file's directory; it must exist
// before anything runs.
void resolve_packing_file(std::string& packing_file, const std::filesystem::path& base_dir) {
  if (packing_file.empty()) return;
  std::filesystem::path path(packing_file);
  if (path.is_relative()) path = (base_dir / path).lexically_normal();
  std::error_code unreadable;  // a name the system refuses (too long) is not a file either
  if (!std::filesystem::is_regular_file(path, unreadable)) {
    throw Error(ErrorKind::refused, "/granules/packing_file",
                echoed(path.string()) + " is not a file",
                "a readable file, relative to the scene file's directory");
  }
  packing_file = path.string();
}

// contact.normal_law and its parameters: the linear law needs its stiffness, Hertz takes
// its stiffness from the materials. "hertz" named is read as absent (one identity).
void check_normal_law(ContactOptions& c) {
  if (c.normal_law == "hertz") c.normal_law.reset();
  if (c.normal_law == "linear" && !c.normal_stiffness_N_per_m) {
    throw Error(ErrorKind::refused, "/contact/normal_stiffness_N_per_m",
                "the linear normal law needs its spring constant",
                "a stiffness in N/m above 0 beside contact.normal_law: \"linear\"");
  }
  if (!c.normal_law && c.normal_stiffness_N_per_m) {
    throw Error(ErrorKind::refused, "/contact/normal_stiffness_N_per_m",
                "the Hertz normal law takes its stiffness from the materials' E and nu",
                "leave it out, or set contact.normal_law: \"linear\"");
  }
}

// The whole load of a parsed document: overrides -> alternatives -> schema -> structs ->
// cross-checks.
Scene load_document(json doc, const std::vector<Override>& overrides,
                    const std::filesystem::path* base_dir) {
  const SceneSchema& schema = scene_schema();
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
      check_normal_law(scene.contact);
      if (base_dir != nullptr) resolve_packing_file(scene.granules.packing_file, *base_dir);
      apply_accuracy_plan(scene);
      return scene;
    }
    ParticleScene scene;
    FieldReader::object_into(doc, scene);
    check_normal_law(scene.contact);
    if (scene.numerics.accuracy_dB) {
      throw Error(ErrorKind::refused, "/numerics/accuracy_dB",
                  "the accuracy planner is for damper scenes",
                  "leave it out of a particle scene and give numerics.time_step_s and "
                  "duration_s");
    }
    if (scene.numerics.stop) {
      throw Error(ErrorKind::refused, "/numerics/stop",
                  "the steady-state stop is for damper scenes",
                  "leave it out of a particle scene, which runs numerics.duration_s");
    }
    check_references(scene);
    return scene;
  });
}

}  // namespace

SceneDocument SceneDocument::read(const std::filesystem::path& file) {
  SceneDocument d = parse(read_text(file, "scene file"), file.string());
  d.base_dir_ = file.parent_path().empty() ? "." : file.parent_path();
  return d;
}

SceneDocument SceneDocument::parse(std::string_view json_text, std::string_view origin) {
  return of(parse_json(json_text, origin));
}

SceneDocument SceneDocument::of(json document) {
  SceneDocument d;
  d.document_ = std::make_shared<const json>(std::move(document));
  return d;
}

Scene SceneDocument::load(const std::vector<Override>& overrides) const {
  return load_document(document(), overrides, base_dir_ ? &*base_dir_ : nullptr);
}

const json& SceneDocument::document() const {
  static const json kNone;
  return document_ ? *document_ : kNone;
}

Scene load_scene(const std::filesystem::path& file, const std::vector<Override>& overrides) {
  return SceneDocument::read(file).load(overrides);
}

Scene parse_scene(std::string_view json_text, const std::vector<Override>& overrides,
                  std::string_view origin) {
  return SceneDocument::parse(json_text, origin).load(overrides);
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
