#pragma once
// What the engine simulates: a damper (the paper's granule-filled link) or an explicit
// set of particles (verification scenes). These structs are the parsed, validated form
// of a scene file (schemas/scene.schema.json). Field names are the file's names, with one
// exception: the granules' material sits flat in the file's "granules" object, so
// GranulesSpec::material.friction is the file's granules.friction_granule (mu2) and
// material.rolling_friction its granules.rolling_friction (engine/io/scene_json.cpp).
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace granudamp {

using Vec3 = Eigen::Vector3d;

// The engine's model version, part of every job's identity: raised with every change that
// can change a result (docs/results.md "Reuse and resume"). Defined in version.cpp, so
// raising it recompiles one file.
extern const char* const kEngineVersion;

enum class LinkModel { base_excited, two_isolator, prescribed };
enum class IntegratorKind { symplectic_euler, velocity_verlet };
// Whether the damped Hertz normal force may become attractive (tensile) before the
// overlap closes (docs/model.md "Contacts"). The e -> alpha map depends on it.
enum class NormalTension { allow, clip };
enum class PackingMethod { lattice, random, poured, pressed };

// The effects a scene switches on. The contact loop is instantiated for exactly this set.
struct Effects {
  bool gravity = true;
  bool friction = true;
  bool rotation = true;
  bool rolling_resistance = false;
};

struct Material {
  double youngs_modulus_Pa = 0;
  double poisson_ratio = 0;
  double density_kg_m3 = 0;
  // Exactly one of restitution (e, reproduced in a two-body impact) or damping_alpha
  // (the Tsuji constant of docs/model.md eq. (9)) is set.
  std::optional<double> restitution;
  std::optional<double> damping_alpha;
  double friction = 0;          // Coulomb coefficient
  double rolling_friction = 0;  // dimensionless rolling-resistance coefficient
};

struct ContactOptions {
  NormalTension normal_tension = NormalTension::clip;
  // The normal law's scene word (contact/laws.hpp): absent is "hertz", the paper's; a scene
  // that names "hertz" is read as absent, so both have one identity.
  std::optional<std::string> normal_law;
  std::optional<double> normal_stiffness_N_per_m;  // the linear law's k
};

// numerics.stop (docs/numerics.md "Stopping at a steady state"): the excitation ends once
// the damping effect has stopped moving, measured over consecutive windows of
// window_cycles drive cycles: the last three windows agree within tolerance_dB, and their
// trend, carried on to duration_s, moves the answer by less than tolerance_dB. Never
// before min_duration_s, never after duration_s. Only one rule, "steady", so far.
struct StopRule {
  double tolerance_dB = 0.05;
  int window_cycles = 10;
  double min_duration_s = 0.1;
};

struct Numerics {
  std::optional<double> time_step_s;  // empty: "auto"
  bool allow_unstable_time_step = false;
  IntegratorKind integrator = IntegratorKind::velocity_verlet;
  double duration_s = 0.1;  // damper: excitation duration; particles: total time
  std::uint64_t seed = 1;
  // Settle phase (damper only): link held still under gravity until the mean kinetic
  // energy per granule falls below settle_kinetic_energy_J, or settle_max_s elapses.
  double settle_max_s = 0.3;
  double settle_kinetic_energy_J = 1e-9;
  // Steady state: the link amplitude over the last steady_state_cycles cycles differs
  // from the preceding window by less than steady_state_tolerance (relative).
  int steady_state_cycles = 10;
  double steady_state_tolerance = 0.01;
  // The job stops with an error if any overlap exceeds this fraction of the radius.
  double max_overlap_fraction = 0.25;
  // Verlet skin as a fraction of the largest diameter.
  double skin_fraction = 0.1;
  // Largest relative speed expected at a contact, for the automatic time step and the
  // stability bound; empty: estimated from the scene.
  std::optional<double> expected_max_speed_m_s;
  // Damper only: a target error (dB) on the damping effect; when set, the loader replaces
  // time_step_s and duration_s by the cheapest measured setting that meets it
  // (engine/accuracy_plan.hpp).
  std::optional<double> accuracy_dB;
  // Damper only: end the excitation early at a steady state; empty: run duration_s.
  std::optional<StopRule> stop;
};

struct Output {
  double sample_interval_s = 1e-4;  // series.csv and VTK snapshot spacing
};

struct LinkSpec {
  double length_m = 0.3;
  double inner_diameter_m = 0.04;
  double mass_kg = 18.0;
  double stiffness_N_per_m = 3.76e7;
  double damping_Ns_per_m = 4.8e3;
  LinkModel model = LinkModel::base_excited;
};

struct ExcitationSpec {
  double frequency_Hz = 230.0;
  // Exactly one is set; amplitude = acceleration / omega^2 (docs/model.md "Excitation").
  std::optional<double> acceleration_m_s2;
  std::optional<double> amplitude_m;
  double displacement_amplitude_m() const;
  double angular_frequency_rad_s() const;
};

struct GranulesSpec {
  // Exactly one of count, mass_kg, fill_ratio (or a packing_file) fixes how many.
  std::optional<int> count;
  std::optional<double> mass_kg;
  std::optional<double> fill_ratio;
  std::string packing_file;  // x y z radius per line (LAMMPS dump or CSV); empty: pour
  PackingMethod packing = PackingMethod::lattice;
  // packing "pressed" only: the axial force the ceiling end cap is pressed in to once it is
  // home at the link's length (docs/model.md "A pressed bed"); empty or 0: home and no
  // further. Optional, so that the scenes of other packings keep their canonical text
  // (and their jobs their identity).
  std::optional<double> end_cap_preload_N;
  double diameter_m = 3e-3;
  Material material;  // material.friction is friction_granule (mu2)
  double friction_wall = 0.3;  // mu1
};

struct WallSpec {
  double youngs_modulus_Pa = 2.06e11;  // steel (docs/model.md "Granules")
  double poisson_ratio = 0.30;
  // Granule-wall restitution; empty: the granules' restitution / damping_alpha.
  std::optional<double> restitution;
};

struct DamperScene {
  LinkSpec link;
  ExcitationSpec excitation;
  GranulesSpec granules;
  WallSpec wall;
  Effects effects;
  Numerics numerics;
  ContactOptions contact;
  Output output;
};

struct ParticleSpec {
  std::string material;
  double diameter_m = 0;
  Vec3 position_m = Vec3::Zero();
  Vec3 velocity_m_s = Vec3::Zero();
  Vec3 angular_velocity_rad_s = Vec3::Zero();
};

struct PlaneWallSpec {
  Vec3 point_m = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  // points into the half-space the particles occupy
  std::string material;
};

// Restitution and friction between two named materials; absent entries follow the
// mixing rule (geometric mean of the two materials' values, as LAMMPS mixes them).
struct PairSpec {
  std::string a, b;
  std::optional<double> restitution;
  std::optional<double> friction;
  std::optional<double> rolling_friction;
};

struct ParticleScene {
  std::map<std::string, Material> materials;
  std::vector<ParticleSpec> particles;
  std::vector<PlaneWallSpec> walls;
  std::vector<PairSpec> pairs;
  Effects effects;
  Numerics numerics;
  ContactOptions contact;
  Output output;
};

using Scene = std::variant<DamperScene, ParticleScene>;

}  // namespace granudamp
