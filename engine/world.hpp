#pragma once
// The DEM state and its time stepper, shared by damper and particle scenes (internal to
// the engine). Walls may move axially with the link; everything else is the same.
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "contact/contact.hpp"
#include "contact/restitution.hpp"
#include "neighbour_list.hpp"
#include "pair_batch.hpp"
#include "result.hpp"
#include "scene.hpp"

namespace granudamp {

// What a scene's contact options and effects ask of the laws; damped: some alpha is not 0.
LawChoice law_choice(const ContactOptions& contact, const Effects& effects, bool damped);

enum class WallShape { plane, cylinder_inside };

struct Wall {
  WallShape shape = WallShape::plane;
  Vec3 point_m = Vec3::Zero();   // plane: a point on it; cylinder: a point on the axis
  Vec3 normal = Vec3::UnitZ();   // plane: towards the particles; cylinder: the axis
  double radius_m = 0;           // cylinder only
  bool moves_with_link = false;  // displaced by the link's z1 along +z
  double axial_speed_m_s = 0;    // its own speed along +z (a pressing end cap), beyond the link's
  int material = 0;              // index into World::wall_materials
  std::string name;
};

// Effective radius R* of a granule of radius r touching a wall (docs/contact-laws.md
// "The bore"): r for a plane, hertz_radius_inside_cylinder_m inside the bore.
double wall_contact_radius_m(const Wall& wall, double r_m);

// Overlap of a granule of radius r at x with a wall, moving walls displaced by link_z
// (positive: touching), and the contact normal from the granule towards the wall. The
// force loop and the energy bookkeeping both measure a wall contact with this. A granule
// clear of the bore costs no root unless exact_gap asks for the gap's size (event timing).
struct WallGap {
  double overlap_m;
  Vec3 normal;
};
[[gnu::always_inline]] inline WallGap wall_gap(const Wall& wall, const Vec3& x_m, double r_m,
                                               double link_z_m, bool exact_gap) {
  if (wall.shape == WallShape::plane) {
    Vec3 p = wall.point_m;
    if (wall.moves_with_link) p.z() += link_z_m;
    return {r_m - (x_m - p).dot(wall.normal), -wall.normal};
  }
  const Vec3 rel = x_m - wall.point_m;
  const Vec3 radial = rel - rel.dot(wall.normal) * wall.normal;
  const double rho2 = radial.squaredNorm();
  const double free_radius = wall.radius_m - r_m;
  if (rho2 <= free_radius * free_radius && !exact_gap) return {-1.0, Vec3::UnitX()};
  const double rho = std::sqrt(rho2);
  return {rho + r_m - wall.radius_m, rho > 0 ? Vec3(radial / rho) : Vec3::UnitX()};
}

// Elastic constants of a wall material; pair constants come from World::wall_pair.
struct WallMaterial {
  double youngs_modulus_Pa = 0, poisson_ratio = 0;
};

// Totals of one force evaluation.
struct StepTally {
  double dissipated_normal_J = 0, dissipated_rolling_J = 0;
  // Friction's dissipation is friction_work_J - friction_spring_change_J, summed apart
  // (Friction::Result); the change includes what springs of opening contacts release.
  double friction_work_J = 0, friction_spring_change_J = 0;
  double link_work_J = 0;
  std::vector<Vec3> wall_force_N;  // force the particles exert on each wall
  double worst_overlap_ratio = 0;  // overlap / radius
  int worst_particle = -1;
  int worst_partner = -1;  // particle index, or -1 - wall for a wall
  double worst_speed_m_s = 0;
};

struct World {
  // Particles (structure of arrays).
  std::vector<Vec3> position_m, velocity_m_s, angular_velocity_rad_s;
  std::vector<Vec3> force_N, torque_Nm;
  std::vector<Vec3> eval_velocity_m_s, eval_angular_velocity_rad_s;  // at force time
  std::vector<double> radius_m, mass_kg, inv_mass, inv_inertia;
  std::vector<int> material;
  int material_count = 1;
  std::vector<PairConstants> pair;  // [ma * material_count + mb]

  std::vector<Wall> walls;
  std::vector<WallMaterial> wall_materials;
  std::vector<PairConstants> wall_pair;                   // [wall * material_count + m]
  std::vector<std::vector<ContactHistory>> wall_history;  // [wall][particle]

  // Link (moving walls): axial displacement and velocity at force time.
  double link_z_m = 0, link_v_m_s = 0;

  Effects effects;
  ContactOptions contact;  // the normal law and its tension (contact/laws.hpp picks from it)
  Vec3 gravity_m_s2 = Vec3(0, -9.81, 0);
  double skin_m = 0;
  double max_overlap_fraction = 0.25;
  int threads = 1;
  double time_s = 0;
  long step = 0;

  NeighbourList neighbours;

  // Contact event log (particle scenes): off for dampers, where it would be huge.
  bool track_events = false;
  std::vector<ContactEvent> events;
  // Contacts per particle from the last evaluation (VTK output); filled on request.
  bool count_contacts = false;
  std::vector<int> contact_count;

  int size() const { return static_cast<int>(position_m.size()); }
  void add_particle(const Vec3& x, const Vec3& v, const Vec3& w, double radius, double density,
                    int material_index);
  // Prepares per-wall histories and thread buffers; call after adding walls/particles.
  void finalise();
  // Contact histories are stored for the tangential spring and for contact events only.
  bool keeps_history() const;
  // Some pair has a damping constant: otherwise no damping term is computed.
  bool damped() const;
  // What the scene asks of the contact laws (contact/laws.hpp picks them from it).
  LawChoice law_choice() const;
  void allocate_history();
  Vec3 wall_velocity(const Wall& w) const {
    if (w.axial_speed_m_s != 0) {
      return Vec3(0, 0, (w.moves_with_link ? link_v_m_s : 0.0) + w.axial_speed_m_s);
    }
    return w.moves_with_link ? Vec3(0, 0, link_v_m_s) : Vec3::Zero();
  }

  // Evaluates all contact forces at the current positions and eval velocities.
  // Throws Error if an overlap exceeds the limit or a value is not finite.
  void compute_forces(double dt_s, StepTally& tally);

  double kinetic_energy_J() const;
  double elastic_energy_J() const;  // Hertz + tangential springs of active contacts
  double potential_energy_J() const;

  // Monodisperse beds (all granules alike) share one contact scale per wall and for
  // pairs; set by finalise().
  bool uniform_particles = false;
  ContactScale uniform_pair_scale{};
  std::vector<ContactScale> uniform_wall_scale;

  // Thread blocks of the force loop (see compute_forces_impl).
  void update_partition();
  std::vector<std::vector<Vec3>> thread_force_, thread_torque_;
  std::vector<int> block_begin_, block_reach_;
  std::vector<PairBatch> pair_batch_;  // one per thread (the batched pair kernel)
  long partition_builds_ = -1;
};

}  // namespace granudamp
