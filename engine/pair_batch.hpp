#pragma once
// Touching granule pairs evaluated in batches, structure of arrays (internal to the force
// loop, engine/world.cpp; docs/performance.md "The batched pair kernel"). The scalar loop
// spends most of a contact's time in a chain of roots and divisions that one contact
// cannot overlap; here the loop gathers the touching pairs of a run of rows, evaluates
// them lane by lane in a loop the compiler vectorises (the laws of engine/contact/, the
// same evaluate_lanes the scalar loop calls, branch-free over the lane type), and hands
// each contact's force back in the order the scalar loop would have applied it. Used
// where every granule is alike (one material, one size); other beds, rolling resistance
// and contact events take the scalar path.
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
  // arms), the overlap and its ratio to the radius (the worst-overlap tally's measure,
  // divided here where eight lanes share one division), and the energy terms of the
  // tallies.
  alignas(64) double fx[kCapacity], fy[kCapacity], fz[kCapacity];
  alignas(64) double tx[kCapacity], ty[kCapacity], tz[kCapacity];
  alignas(64) double overlap[kCapacity],
      overlap_ratio[kCapacity], normal_J[kCapacity], work_J[kCapacity], spring_change_J[kCapacity];
};

// Evaluates every contact of the batch with the laws of evaluate_lanes<Model>
// (contact/contact.hpp), the same text the scalar loop runs, for two equal granules of
// radius r_m (arms r_m, scale s, constants p), with the history's displacement advanced in
// the batch's arrays. Rolling resistance is not here.
template <class Model>
void evaluate_batch(PairBatch& q, const PairConstants& p, const ContactScale& s, double r_m,
                    double dt_s) {
  static_assert(!Model::rolling::enabled, "rolling resistance takes the scalar path");
  const double rsum = 2 * r_m;
  const LawConstants<Model> k = LawConstants<Model>::of(p, s);
  const int count = q.count;
  // GCC is told the lanes are independent (ivdep), not asked for `omp simd`: OpenMP's
  // lowering runs before inlining and turns the loop's lane structs (lanes.hpp), whose
  // address the laws take, into per-lane arrays of structs, which the vectoriser then
  // refuses ("no vectype"). With ivdep the inlined laws are scalarised first and every
  // instantiation vectorises (-fopt-info-vec: "loop vectorized using 64 byte vectors").
  // clang (the fuzz build, with sanitizers) is left to its own vectoriser.
#ifndef __clang__
#pragma GCC ivdep
#endif
  for (int c = 0; c < count; ++c) {
    const double dist = std::sqrt(q.dist2[c]);
    LaneContact lc;
    lc.normal = {q.dx[c] / dist, q.dy[c] / dist, q.dz[c] / dist};
    lc.overlap_m = rsum - dist;
    lc.relative_velocity_m_s = {q.vx[c], q.vy[c], q.vz[c]};
    // (r_a omega_a + r_b omega_b) x n
    if constexpr (Model::rotation) {
      lc.relative_velocity_m_s =
          lc.relative_velocity_m_s + cross({q.wx[c], q.wy[c], q.wz[c]}, lc.normal);
    }
    if constexpr (Model::friction::enabled) {
      lc.tangential_displacement_m = {q.xix[c], q.xiy[c], q.xiz[c]};
      lc.prev_overlap_m = q.prev_overlap[c];
    } else {
      lc.tangential_displacement_m = {0, 0, 0};
      lc.prev_overlap_m = 0;
    }
    const LaneForce f = evaluate_lanes<Model>(p, k, lc, dt_s);
    // r n x f_t, for both granules (equal arms)
    const Lane3 torque = r_m * cross(lc.normal, f.tangential_force_N);
    q.vx[c] = lc.relative_velocity_m_s.x;
    q.vy[c] = lc.relative_velocity_m_s.y;
    q.vz[c] = lc.relative_velocity_m_s.z;
    if constexpr (Model::friction::enabled) {
      q.xix[c] = f.tangential_displacement_m.x;
      q.xiy[c] = f.tangential_displacement_m.y;
      q.xiz[c] = f.tangential_displacement_m.z;
    }
    q.fx[c] = f.force_on_a_N.x;
    q.fy[c] = f.force_on_a_N.y;
    q.fz[c] = f.force_on_a_N.z;
    q.tx[c] = torque.x;
    q.ty[c] = torque.y;
    q.tz[c] = torque.z;
    q.overlap[c] = lc.overlap_m;
    q.overlap_ratio[c] = lc.overlap_m / r_m;
    q.normal_J[c] = f.dissipated_normal_J;
    q.work_J[c] = f.friction_work_J;
    q.spring_change_J[c] = f.friction_spring_change_J;
  }
}

}  // namespace granudamp
