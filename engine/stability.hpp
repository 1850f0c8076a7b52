#pragma once
// Stability limits of the engine's explicit update for one linearised mode
// (docs/numerics.md "Stability bound", derived from the one-step amplification matrix).
//
// Both integrators (symplectic Euler and velocity Verlet) advance the positions by the
// same recurrence (Verlet's half-step velocities are Euler's velocities), and both
// evaluate the damping with the velocity predicted to the force instant,
// v_eval = u + a dt / 2 (u the half-step velocity, a the last acceleration). For a mode
// x'' = -omega^2 x - 2 zeta omega v with w = omega dt the one-step map of (x/dt, u, a dt)
// has a real eigenvalue that crosses -1 first (no complex pair leaves the unit circle
// earlier, checked numerically for zeta in [0, 10]), which gives closed forms:
#include <cmath>

namespace granudamp {

// A position-coupled mode (normal contact, the link oscillator): the overlap follows the
// drift x += dt u. Characteristic polynomial
//   l^3 - (2 - w^2 - 3 zeta w) l^2 + (1 - 4 zeta w) l + zeta w,
// at l = -1: w^2 + 8 zeta w - 4 = 0, so w_max = 2 (sqrt(1 + 4 zeta^2) - 2 zeta).
inline double normal_mode_step_limit_s(double omega_rad_s, double zeta) {
  return 2.0 * (std::sqrt(1.0 + 4.0 * zeta * zeta) - 2.0 * zeta) / omega_rad_s;
}

// The tangential spring of a contact: its displacement grows by dt v_eval (the predicted
// relative velocity, half a step ahead of the drift). Characteristic polynomial
//   l^3 - (2 - 1.5 w^2 - 3 zeta w) l^2 + (1 - 4 zeta w - 0.5 w^2) l + zeta w,
// at l = -1: w^2 + 4 zeta w - 2 = 0, so w_max = sqrt(2) (sqrt(1 + 2 zeta^2) - sqrt(2) zeta).
inline double tangential_mode_step_limit_s(double omega_rad_s, double zeta) {
  return std::sqrt(2.0) * (std::sqrt(1.0 + 2.0 * zeta * zeta) - std::sqrt(2.0) * zeta) /
         omega_rad_s;
}

}  // namespace granudamp
