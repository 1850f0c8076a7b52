#pragma once
// Touching granule pairs evaluated in batches, structure of arrays (internal to the force
// loop, engine/world.cpp; docs/performance.md "The batched pair kernel"). The scalar loop
// spends most of a contact's time in a chain of roots and divisions that one contact
// cannot overlap; here the loop gathers the touching pairs of a run of rows, evaluates
// them lane by lane in a loop the compiler vectorises (the laws' formulas of
// engine/contact/, written out per component, with the branches of the tangential
// spring as selects), and hands each contact's force back in the order the scalar loop
// would have applied it. Used where every granule is alike (one material, one size);
// other beds, rolling resistance and contact events take the scalar path.
#include <cmath>

#include "contact/contact.hpp"

namespace granudamp {

struct PairBatch {
  static constexpr int kCapacity = 128;
  int count = 0;
  // Where each contact came from: its list slot and its two granules (a < b).
  alignas(64) int slot[kCapacity];
  alignas(64) int a[kCapacity];
  alignas(64) int b[kCapacity];
  // Gathered: separation x_b - x_a and its square, v_a - v_b (the contact point's full
  // relative velocity once evaluated), the spin term r_a omega_a + r_b omega_b, the
  // stored tangential displacement and last step's overlap.
  alignas(64) double dx[kCapacity], dy[kCapacity], dz[kCapacity], dist2[kCapacity];
  alignas(64) double vx[kCapacity], vy[kCapacity], vz[kCapacity];
  alignas(64) double wx[kCapacity], wy[kCapacity], wz[kCapacity];
  alignas(64) double xix[kCapacity], xiy[kCapacity], xiz[kCapacity], prev_overlap[kCapacity];
  // Computed: force and torque on a (b gets minus the force and the same torque: equal
  // arms), the overlap, and the energy terms of the tallies.
  alignas(64) double fx[kCapacity], fy[kCapacity], fz[kCapacity];
  alignas(64) double tx[kCapacity], ty[kCapacity], tz[kCapacity];
  alignas(64) double overlap[kCapacity], normal_J[kCapacity], work_J[kCapacity],
      spring_change_J[kCapacity];
};

// Evaluates every contact of the batch: the same laws as evaluate_contact<Model> for two
// equal granules of radius r_m (arms r_m, scale s, constants p), with the history's
// displacement advanced in the batch's arrays. Rolling resistance is not here.
template <class Model>
void evaluate_batch(PairBatch& q, const PairConstants& p, const ContactScale& s, double r_m,
                    double dt_s) {
  static_assert(!Model::rolling::enabled, "rolling resistance takes the scalar path");
  const double rsum = 2 * r_m;
  const double k_n = Hertz::stiffness(p.E_star_Pa, s.sqrt_R_star);
  [[maybe_unused]] double damping_constant = 0;
  if constexpr (Model::damping::enabled) {
    damping_constant = Model::damping::coefficient(p, s.sqrt_m_star, s.quarter_R_star, 1.0);
  }
  const int count = q.count;
  // GCC is asked to vectorise; clang (the fuzz build, with sanitizers) would turn a
  // refused request into a -Werror failure, so it is left to its own vectoriser.
#ifndef __clang__
#pragma omp simd
#endif
  for (int c = 0; c < count; ++c) {
    const double dist = std::sqrt(q.dist2[c]);
    const double nx = q.dx[c] / dist, ny = q.dy[c] / dist, nz = q.dz[c] / dist;
    const double delta = rsum - dist;
    double vrx = q.vx[c], vry = q.vy[c], vrz = q.vz[c];
    if constexpr (Model::rotation) {
      // (r_a omega_a + r_b omega_b) x n
      const double sx = q.wx[c], sy = q.wy[c], sz = q.wz[c];
      vrx += sy * nz - sz * ny;
      vry += sz * nx - sx * nz;
      vrz += sx * ny - sy * nx;
    }
    const double sqrt_delta = std::sqrt(delta);
    const double elastic = Hertz::force_N(k_n, delta, sqrt_delta);
    const double v_n = vrx * nx + vry * ny + vrz * nz;
    double f_n = elastic, c_n = 0, normal_J = 0;
    if constexpr (Model::damping::enabled) {
      c_n = damping_constant * std::sqrt(sqrt_delta);
      f_n = elastic + c_n * v_n;
      if constexpr (Model::damping::clip) f_n = f_n > 0 ? f_n : 0.0;
      normal_J = (f_n - elastic) * v_n * dt_s;
    }
    double fx = -f_n * nx, fy = -f_n * ny, fz = -f_n * nz;
    double work_J = 0, spring_change_J = 0, tx = 0, ty = 0, tz = 0;
    if constexpr (Model::friction::enabled) {
      const double vtx = vrx - v_n * nx, vty = vry - v_n * ny, vtz = vrz - v_n * nz;
      const double k_t = Friction::stiffness(p.G_star_Pa, s.sqrt_R_star, sqrt_delta);
      double xx = q.xix[c], xy = q.xiy[c], xz = q.xiz[c];
      // Friction::force: rotate the stored displacement into the tangent plane keeping
      // its length, rescaled to keep its energy; a select where there is none.
      const double xi_len2 = xx * xx + xy * xy + xz * xz;
      const double prev = q.prev_overlap[c] > 0 ? q.prev_overlap[c] : delta;
      const double along = xx * nx + xy * ny + xz * nz;
      const double px = xx - along * nx, py = xy - along * ny, pz = xz - along * nz;
      const double len2 = px * px + py * py + pz * pz;
      // Every lane computes both sides of a branch (from safe operands) and selects, so
      // the loop has no control flow for the vectoriser to refuse.
      const bool rescale = (xi_len2 > 0) & (len2 > 0);
      const double rescaled =
          std::sqrt(xi_len2 / (len2 > 0 ? len2 : 1.0) * std::sqrt(prev / delta));
      const double scale = rescale ? rescaled : 1.0;
      xx = xi_len2 > 0 ? px * scale : xx;
      xy = xi_len2 > 0 ? py * scale : xy;
      xz = xi_len2 > 0 ? pz * scale : xz;
      const double stored_before = 0.5 * k_t * (xx * xx + xy * xy + xz * xz);
      xx += vtx * dt_s;
      xy += vty * dt_s;
      xz += vtz * dt_s;
      double ftx = -k_t * xx, fty = -k_t * xy, ftz = -k_t * xz;
      if constexpr (Model::damping::enabled) {
        const double c_t = c_n * p.tangential_damping_ratio;
        ftx -= c_t * vtx;
        fty -= c_t * vty;
        ftz -= c_t * vtz;
      }
      const double limit = p.friction * std::abs(f_n);
      const double ft2 = ftx * ftx + fty * fty + ftz * ftz;
      const bool slip = ft2 > limit * limit;
      // Gross slip: the force at the Coulomb limit, the spring holding just that.
      const double at_limit = limit / std::sqrt(ft2 > 0 ? ft2 : 1.0);
      const double cut = slip ? at_limit : 1.0;
      ftx *= cut;
      fty *= cut;
      ftz *= cut;
      const double carried_x = -ftx / k_t, carried_y = -fty / k_t, carried_z = -ftz / k_t;
      xx = slip ? carried_x : xx;
      xy = slip ? carried_y : xy;
      xz = slip ? carried_z : xz;
      work_J = -(ftx * vtx + fty * vty + ftz * vtz) * dt_s;
      spring_change_J = 0.5 * k_t * (xx * xx + xy * xy + xz * xz) - stored_before;
      q.xix[c] = xx;
      q.xiy[c] = xy;
      q.xiz[c] = xz;
      fx += ftx;
      fy += fty;
      fz += ftz;
      if constexpr (Model::rotation) {
        // r n x f_t, for both granules (equal arms)
        tx = r_m * (ny * ftz - nz * fty);
        ty = r_m * (nz * ftx - nx * ftz);
        tz = r_m * (nx * fty - ny * ftx);
      }
    }
    q.vx[c] = vrx;
    q.vy[c] = vry;
    q.vz[c] = vrz;
    q.fx[c] = fx;
    q.fy[c] = fy;
    q.fz[c] = fz;
    q.tx[c] = tx;
    q.ty[c] = ty;
    q.tz[c] = tz;
    q.overlap[c] = delta;
    q.normal_J[c] = normal_J;
    q.work_J[c] = work_J;
    q.spring_change_J[c] = spring_change_J;
  }
}

}  // namespace granudamp
