#include "stepper.hpp"

#include <algorithm>
#include <cmath>

#include "parallel.hpp"

namespace granudamp {

namespace {
// The integrator's loops are too short to share below this many granules.
constexpr int kSerialUpTo = 2000;
}  // namespace

double LinkOscillator::z2(double t) const {
  return excited ? amplitude_m * std::sin(omega_rad_s * (t - time_origin_s)) : 0.0;
}
double LinkOscillator::z2_velocity(double t) const {
  return excited ? amplitude_m * omega_rad_s * std::cos(omega_rad_s * (t - time_origin_s)) : 0.0;
}
double LinkOscillator::z2_acceleration(double t) const {
  return excited ? -amplitude_m * omega_rad_s * omega_rad_s *
                       std::sin(omega_rad_s * (t - time_origin_s))
                 : 0.0;
}

double LinkOscillator::acceleration(double t, double granule_force) const {
  // docs/model.md "Link dynamics": base-excited m0 z1'' = k(z2 - z1) + c(z2' - z1') + F;
  // two-isolator (paper eq. (1) as printed): k(z2 - 2 z1) + c(z2' - 2 z1') + F.
  const double n = model == LinkModel::two_isolator ? 2.0 : 1.0;
  return (stiffness_N_per_m * (z2(t) - n * z_m) +
          damping_Ns_per_m * (z2_velocity(t) - n * v_eval_m_s) + granule_force) /
         mass_kg;
}

void EnergyAccumulator::start(const World& w, bool synchronised) {
  link_work_J = normal_J = friction_J = rolling_J = 0;
  double ke = 0;
  for (int i = 0; i < w.size(); ++i) {
    const Vec3& v = synchronised ? w.velocity_m_s[i] : w.eval_velocity_m_s[i];
    const Vec3& om = synchronised ? w.angular_velocity_rad_s[i] : w.eval_angular_velocity_rad_s[i];
    ke += 0.5 * w.mass_kg[i] * v.squaredNorm();
    if (w.effects.rotation) ke += 0.5 / w.inv_inertia[i] * om.squaredNorm();
  }
  kinetic0_J = ke;
  elastic0_J = w.elastic_energy_J();
  potential0_J = w.potential_energy_J();
}

EnergyBudget EnergyAccumulator::finish(const World& w, bool synchronised) const {
  EnergyAccumulator end;
  end.start(w, synchronised);
  EnergyBudget b;
  b.work_by_link_J = link_work_J;
  b.work_by_gravity_J = potential0_J - end.potential0_J;
  b.dissipated_normal_J = normal_J;
  b.dissipated_friction_J = friction_J;
  b.dissipated_rolling_J = rolling_J;
  b.kinetic_initial_J = kinetic0_J;
  b.kinetic_final_J = end.kinetic0_J;
  b.elastic_initial_J = elastic0_J;
  b.elastic_final_J = end.elastic0_J;
  const double in = b.work_by_link_J + b.work_by_gravity_J;
  const double out = normal_J + friction_J + rolling_J;
  const double stored = (b.kinetic_final_J + b.elastic_final_J) - (kinetic0_J + elastic0_J);
  const double scale = std::max({std::abs(b.work_by_link_J) + std::abs(b.work_by_gravity_J), out,
                                 kinetic0_J + elastic0_J, 1e-300});
  b.relative_balance_error = std::abs(in - out - stored) / scale;
  return b;
}

Stepper::Stepper(World& world, LinkOscillator& link, IntegratorKind kind, double dt_s)
    : w_(world), link_(link), kind_(kind), dt_s_(dt_s) {}

void Stepper::initialise() {
  for (int i = 0; i < w_.size(); ++i) {
    w_.eval_velocity_m_s[i] = w_.velocity_m_s[i];
    w_.eval_angular_velocity_rad_s[i] = w_.angular_velocity_rad_s[i];
  }
  link_.v_eval_m_s = link_.v_m_s;
  evaluate();
  restart_energy();
}

void Stepper::evaluate() {
  w_.link_z_m = link_.z_m;
  w_.link_v_m_s = link_.enabled ? link_.v_eval_m_s : 0.0;
  w_.neighbours.update(w_.position_m, w_.radius_m, w_.skin_m);
  tally_ = StepTally{};
  w_.compute_forces(dt_s_, tally_);
  double axial = 0;
  for (std::size_t k = 0; k < w_.walls.size(); ++k) {
    if (w_.walls[k].moves_with_link) axial += tally_.wall_force_N[k].z();
  }
  link_.granule_force_N = axial;
  if (link_.enabled && link_.model != LinkModel::prescribed && link_.excited) {
    link_.a_m_s2 = link_.acceleration(w_.time_s, axial);
  } else {
    link_.a_m_s2 = link_.model == LinkModel::prescribed ? link_.z2_acceleration(w_.time_s) : 0.0;
  }
}

void Stepper::kick(double fraction) {
  const double h = fraction * dt_s_;
  const Vec3 g = w_.effects.gravity ? w_.gravity_m_s2 : Vec3::Zero();
  const bool rotation = w_.effects.rotation;
  const int n = w_.size();
  // The loops take plain pointers and values: a store through a captured reference
  // could alias h or dt_s_, and the compiler would reload them every iteration.
  Vec3* v = w_.velocity_m_s.data();
  Vec3* om = w_.angular_velocity_rad_s.data();
  const Vec3 *f = w_.force_N.data(), *t = w_.torque_Nm.data();
  const double *inv_m = w_.inv_mass.data(), *inv_i = w_.inv_inertia.data();
  parallel_for(n, w_.threads, kSerialUpTo, [=](int i) {
    v[i] += h * (f[i] * inv_m[i] + g);
    if (rotation) om[i] += h * inv_i[i] * t[i];
  });
  if (link_.enabled && link_.model != LinkModel::prescribed) link_.v_m_s += h * link_.a_m_s2;
}

void Stepper::drift() {
  const int n = w_.size();
  Vec3* x = w_.position_m.data();
  const Vec3* v = w_.velocity_m_s.data();
  const double dt = dt_s_;
  parallel_for(n, w_.threads, kSerialUpTo, [=](int i) { x[i] += dt * v[i]; });
  if (link_.enabled && link_.model != LinkModel::prescribed) link_.z_m += dt_s_ * link_.v_m_s;
  w_.time_s += dt_s_;
  ++w_.step;
  if (link_.model == LinkModel::prescribed && link_.enabled) {
    link_.z_m = link_.z2(w_.time_s);
    link_.v_m_s = link_.z2_velocity(w_.time_s);
  }
}

void Stepper::predict() {
  // Velocity at the force instant from the half-step velocity and the last acceleration.
  const double h = 0.5 * dt_s_;
  const Vec3 g = w_.effects.gravity ? w_.gravity_m_s2 : Vec3::Zero();
  const bool rotation = w_.effects.rotation;
  const int n = w_.size();
  Vec3 *v_eval = w_.eval_velocity_m_s.data(), *om_eval = w_.eval_angular_velocity_rad_s.data();
  const Vec3 *v = w_.velocity_m_s.data(), *om = w_.angular_velocity_rad_s.data();
  const Vec3 *f = w_.force_N.data(), *t = w_.torque_Nm.data();
  const double *inv_m = w_.inv_mass.data(), *inv_i = w_.inv_inertia.data();
  parallel_for(n, w_.threads, kSerialUpTo, [=](int i) {
    v_eval[i] = v[i] + h * (f[i] * inv_m[i] + g);
    if (rotation) om_eval[i] = om[i] + h * inv_i[i] * t[i];
  });
  link_.v_eval_m_s = link_.model == LinkModel::prescribed ? link_.v_m_s
                                                          : link_.v_m_s + h * link_.a_m_s2;
}

void Stepper::step() {
  if (kind_ == IntegratorKind::velocity_verlet) {
    kick(0.5);
    drift();
    predict();
    evaluate();
    kick(0.5);
  } else {
    kick(1.0);
    drift();
    predict();
    evaluate();
  }
  // Trapezoidal rule between the previous and this force instant.
  energy_.link_work_J += 0.5 * (previous_.link_work_J + tally_.link_work_J);
  energy_.normal_J += 0.5 * (previous_.dissipated_normal_J + tally_.dissipated_normal_J);
  energy_.friction_J += 0.5 * (previous_.friction_work_J + tally_.friction_work_J) -
                        tally_.friction_spring_change_J;  // exact: counted once, in full
  energy_.rolling_J += 0.5 * (previous_.dissipated_rolling_J + tally_.dissipated_rolling_J);
  previous_ = tally_;
}

void Stepper::restart_energy() {
  energy_.start(w_, synchronised());
  previous_ = tally_;
}

}  // namespace granudamp
