#pragma once
// Time integration of a World and (optionally) the link oscillator, with the energy
// bookkeeping of EnergyBudget. Integrators (docs/model.md "Integration"):
//  - symplectic-euler, paper eqs. (5)-(7): v += a dt; x += v dt;
//  - velocity-verlet: half kick, drift, force, half kick.
// Both evaluate the damping forces with a velocity predicted to the force instant
// (v + a dt/2 from the half-step velocity), not the half-step velocity itself, which
// would bias e = 0.04 low by about 6 % at dt = 1e-6 s.
#include <functional>

#include "world.hpp"

namespace granudamp {

// The link's axial degree of freedom (docs/model.md "Link dynamics").
struct LinkOscillator {
  bool enabled = false;       // false: walls fixed
  LinkModel model = LinkModel::base_excited;
  double mass_kg = 0, stiffness_N_per_m = 0, damping_Ns_per_m = 0;
  double omega_rad_s = 0, amplitude_m = 0;
  bool excited = true;        // false during settling: link held still, z2 = 0
  double time_origin_s = 0;   // z2 = a sin(omega (t - origin))
  double z_m = 0, v_m_s = 0, a_m_s2 = 0, v_eval_m_s = 0;
  double granule_force_N = 0;  // axial force of the granules on the link, last evaluation
  double z2(double t) const;
  double z2_velocity(double t) const;
  double z2_acceleration(double t) const;
  double acceleration(double t, double granule_force_N) const;
};

struct EnergyAccumulator {
  double link_work_J = 0, normal_J = 0, friction_J = 0, rolling_J = 0;
  double kinetic0_J = 0, elastic0_J = 0, potential0_J = 0;
  void start(const World& w, bool synchronised_velocities);
  EnergyBudget finish(const World& w, bool synchronised_velocities) const;
};

class Stepper {
 public:
  Stepper(World& world, LinkOscillator& link, IntegratorKind kind, double dt_s);
  // Evaluates the forces at the initial state; call once before step().
  void initialise();
  void step();
  // Starts a new energy budget from the current state (e.g. after settling).
  void restart_energy();
  // Instead of initialise(), for a state restored by hand (a checkpoint): the tally of the
  // last evaluation, which the next step's trapezoidal energy sums start from. The energy
  // ledger is restored through energy().
  void resume(const StepTally& last) { tally_ = previous_ = last; }
  const StepTally& tally() const { return tally_; }
  EnergyAccumulator& energy() { return energy_; }
  double dt() const { return dt_s_; }
  // Velocities at integer time steps (velocity Verlet) or predicted ones (Euler).
  bool synchronised() const { return kind_ == IntegratorKind::velocity_verlet; }

 private:
  void evaluate();
  void kick(double fraction);
  void drift();
  void predict();
  World& w_;
  LinkOscillator& link_;
  IntegratorKind kind_;
  double dt_s_;
  StepTally tally_, previous_;
  EnergyAccumulator energy_;
};

}  // namespace granudamp
