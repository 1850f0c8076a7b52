#pragma once
// The DEM state and its time stepper, shared by damper and particle scenes (internal to
// the engine). Walls may move axially with the link; everything else is the same.
#include <memory>
#include <string>
#include <vector>

#include "contact_laws.hpp"
#include "neighbour_list.hpp"
#include "result.hpp"
#include "scene.hpp"

namespace granudamp {

enum class WallShape { plane, cylinder_inside };

struct Wall {
  WallShape shape = WallShape::plane;
  Vec3 point_m = Vec3::Zero();   // plane: a point on it; cylinder: a point on the axis
  Vec3 normal = Vec3::UnitZ();   // plane: towards the particles; cylinder: the axis
  double radius_m = 0;           // cylinder only
  bool moves_with_link = false;  // displaced by the link's z1 along +z
  int material = 0;              // index into World::wall_materials
  std::string name;
};

// Effective radius R* of a granule of radius r touching a wall (docs/contact-laws.md
// "Bore"): r for a plane; inside a cylinder of radius R the relative curvatures are 1/r
// along the axis and 1/r - 1/R around it, and Hertz's non-conformal contact gives
// R* = sqrt(R' R'') / F2^3 with Johnson's (Greenwood's) approximation of the ellipticity
// factor of the approach, F2 = 1 - ((R''/R')^0.0684 - 1)^1.531.
double wall_contact_radius_m(const Wall& wall, double r_m);

// Elastic constants of a wall material; pair constants come from World::wall_pair.
struct WallMaterial {
  double youngs_modulus_Pa = 0, poisson_ratio = 0;
};

// Totals of one force evaluation.
struct StepTally {
  double dissipated_normal_J = 0, dissipated_friction_J = 0, dissipated_rolling_J = 0;
  double link_work_J = 0;
  std::vector<Vec3> wall_force_N;  // force the particles exert on each wall
  double worst_overlap_ratio = 0;  // overlap / radius
  int worst_particle = -1;
  int worst_partner = -1;   // particle index, or -1 - wall for a wall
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
  std::vector<PairConstants> wall_pair;  // [wall * material_count + m]
  std::vector<std::vector<ContactHistory>> wall_history;  // [wall][particle]

  // Link (moving walls): axial displacement and velocity at force time.
  double link_z_m = 0, link_v_m_s = 0;

  Effects effects;
  NormalTension normal_tension = NormalTension::clip;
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
  void add_particle(const Vec3& x, const Vec3& v, const Vec3& w, double radius,
                    double density, int material_index);
  // Prepares per-wall histories and thread buffers; call after adding walls/particles.
  void finalise();
  Vec3 wall_velocity(const Wall& w) const {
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
  ContactScale uniform_pair_scale;
  std::vector<ContactScale> uniform_wall_scale;

  // Thread blocks of the force loop (see compute_forces_impl).
  void update_partition();
  std::vector<std::vector<Vec3>> thread_force_, thread_torque_;
  std::vector<int> block_begin_, block_reach_;
  long partition_builds_ = -1;
};

// Pair constants from two materials (docs/model.md "Contacts": combined elastic constants).
PairConstants make_pair_constants(double E1_Pa, double nu1, double E2_Pa, double nu2,
                                  double alpha, double friction, double rolling_friction);

// Tsuji alpha giving restitution e in a two-body impact (docs/model.md "Contacts"):
// closed form when tension is allowed, solved numerically when the force is clipped.
double alpha_for_restitution(double restitution, NormalTension tension);
// Restitution of a two-body impact with Tsuji constant alpha, from the dimensionless
// impact equation x'' = -x^1.5 - alpha x^0.25 x' (independent of speed and material).
double restitution_for_alpha(double alpha, NormalTension tension);

// Hertz impact of two bodies (closed form): contact duration, peak overlap and force.
struct HertzImpact {
  double duration_s, peak_overlap_m, peak_force_N;
};
HertzImpact hertz_impact(double E_star_Pa, double R_star_m, double m_star_kg,
                         double speed_m_s);

}  // namespace granudamp
