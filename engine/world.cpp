#include "world.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "contact/laws.hpp"
#include "error.hpp"
#include "parallel.hpp"

namespace granudamp {

void World::add_particle(const Vec3& x, const Vec3& v, const Vec3& w, double radius, double density,
                         int material_index) {
  const double mass = density * 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
  position_m.push_back(x);
  velocity_m_s.push_back(v);
  angular_velocity_rad_s.push_back(w);
  eval_velocity_m_s.push_back(v);
  eval_angular_velocity_rad_s.push_back(w);
  force_N.push_back(Vec3::Zero());
  torque_Nm.push_back(Vec3::Zero());
  radius_m.push_back(radius);
  mass_kg.push_back(mass);
  inv_mass.push_back(1.0 / mass);
  inv_inertia.push_back(1.0 / (0.4 * mass * radius * radius));  // solid sphere
  material.push_back(material_index);
}

bool World::keeps_history() const {
  return effects.friction || track_events;
}

bool World::damped() const {
  auto any = [](const std::vector<PairConstants>& v) {
    return std::any_of(v.begin(), v.end(), [](const PairConstants& p) { return p.alpha != 0; });
  };
  return any(pair) || any(wall_pair);
}

LawChoice law_choice(const ContactOptions& contact, const Effects& effects, bool damped) {
  LawChoice c;
  if (contact.normal_law) c.normal_law = *contact.normal_law;
  c.damped = damped;
  c.clip = contact.normal_tension == NormalTension::clip;
  c.friction = effects.friction;
  c.rotation = effects.rotation;
  c.rolling_resistance = effects.rolling_resistance;
  return c;
}

LawChoice World::law_choice() const { return granudamp::law_choice(contact, effects, damped()); }


void World::allocate_history() {
  const bool keep = keeps_history();
  neighbours.keep_history(keep);
  wall_history.assign(keep ? walls.size() : 0, std::vector<ContactHistory>(position_m.size()));
}

void World::finalise() {
  allocate_history();
  threads = std::max(1, threads);
  thread_force_.assign(threads, std::vector<Vec3>(position_m.size(), Vec3::Zero()));
  thread_torque_.assign(threads, std::vector<Vec3>(position_m.size(), Vec3::Zero()));
  pair_batch_.resize(threads);
  partition_builds_ = -1;
  contact_count.assign(position_m.size(), 0);
  neighbours.invalidate();
  uniform_particles = !position_m.empty();
  for (int i = 1; i < size(); ++i) {
    uniform_particles = uniform_particles && radius_m[i] == radius_m[0] && mass_kg[i] == mass_kg[0];
  }
  if (uniform_particles) {
    const double r = radius_m[0], m = mass_kg[0];
    uniform_pair_scale = ContactScale::of(r / 2, m / 2);
    uniform_wall_scale.clear();
    for (const Wall& wall : walls) {
      uniform_wall_scale.push_back(ContactScale::of(wall_contact_radius_m(wall, r), m));
    }
  }
}

double wall_contact_radius_m(const Wall& wall, double r_m) {
  return wall.shape == WallShape::plane ? r_m : hertz_radius_inside_cylinder_m(r_m, wall.radius_m);
}

namespace {

// Per-thread partial tallies, combined in thread order so results are bit-identical for
// a given thread count.
struct ThreadTally {
  double normal = 0, friction_work = 0, friction_spring_change = 0, rolling = 0, link_work = 0;
  std::vector<Vec3> wall_force;
  double worst_ratio = 0;
  int worst_particle = -1, worst_partner = -1;
  double worst_speed = 0;
};

// Opens, updates and closes contact events (particle scenes, single thread).
void track_event(World& w, ContactHistory& h, int a, int b, int wall, double overlap,
                 double normal_force, double dt) {
  if (overlap > 0) {
    if (h.event < 0) {
      ContactEvent e;
      e.a = a;
      e.b = b;
      e.wall = wall;
      // Interpolate the instant the gap closed between the previous step and this one.
      const double prev = h.overlap_m;
      const double frac = prev < 0 ? -prev / (overlap - prev) : 0.0;
      e.start_s = w.time_s - dt + frac * dt;
      h.event = static_cast<int>(w.events.size());
      w.events.push_back(e);
    }
    ContactEvent& e = w.events[h.event];
    e.peak_overlap_m = std::max(e.peak_overlap_m, overlap);
    e.peak_normal_force_N = std::max(e.peak_normal_force_N, normal_force);
  } else if (h.event >= 0) {
    ContactEvent& e = w.events[h.event];
    const double prev = h.overlap_m;
    const double frac = prev > 0 ? prev / (prev - overlap) : 0.0;
    e.duration_s = w.time_s - dt + frac * dt - e.start_s;
    e.ended = true;
    h.event = -1;
  }
}

// A pair or wall contact with no overlap this step (event-tracking mode): closes its
// event if one was open and keeps the gap for timing the next touch.
void separated(World& w, ContactHistory& h, int a, int b, int wall, double overlap, double dt) {
  track_event(w, h, a, b, wall, overlap, 0, dt);
  h.overlap_m = overlap;
  h.active = false;
  h.tangential_displacement_m.setZero();
}

// The force loop, written once for every contact model. Each thread owns a contiguous
// block of particles [begin, end) and writes their forces directly; a pair (i, j > i)
// whose j lies past the block goes to the thread's overflow buffer, which covers
// [end, reach). Granules are sorted along the tube axis, so the overflow is a thin slice;
// it is added in a fixed order afterwards (bit-identical for a given thread count).
template <class Model, bool kEvents>
void compute_forces_impl(World& w, double dt, StepTally& tally) {
  // A contact history is kept for the tangential spring and for timing contact events.
  constexpr bool kHistory = Model::needs_history || kEvents;
  constexpr bool kRotation = Model::rotation;
  // The batched pair kernel (pair_batch.hpp) serves beds of equal granules; events and
  // rolling resistance take the scalar path.
  constexpr bool kBatchable = !kEvents && !Model::rolling::enabled;
  const bool batched = kBatchable && w.uniform_particles && w.material_count == 1 &&
                       static_cast<int>(w.pair_batch_.size()) >= w.threads;
  const int n = w.size();
  const int threads = w.threads;
  const auto& start = w.neighbours.start();
  const auto& nb = w.neighbours.neighbour();
  ContactHistory* hist = kHistory ? w.neighbours.history().data() : nullptr;
  const int nwalls = static_cast<int>(w.walls.size());
  std::vector<ThreadTally> partial(threads);
  const int M = w.material_count;

  w.update_partition();
  const std::vector<int>& begin = w.block_begin_;
  const std::vector<int>& reach = w.block_reach_;
  parallel_region(threads, [&](const int tid) {
    const int i_begin = begin[tid], i_end = begin[tid + 1], i_reach = reach[tid];
    Vec3* f = w.force_N.data();
    Vec3* t = w.torque_Nm.data();
    Vec3* f_over = w.thread_force_[tid].data();
    Vec3* t_over = w.thread_torque_[tid].data();
    for (int i = i_begin; i < i_end; ++i) {
      f[i].setZero();
      if constexpr (kRotation) t[i].setZero();
    }
    for (int i = i_end; i < i_reach; ++i) {
      f_over[i].setZero();
      if constexpr (kRotation) t_over[i].setZero();
    }
    ThreadTally& my = partial[tid];
    my.wall_force.assign(nwalls, Vec3::Zero());
    const Vec3* x = w.position_m.data();
    const Vec3* v = w.eval_velocity_m_s.data();
    const Vec3* om = w.eval_angular_velocity_rad_s.data();
    const double* r = w.radius_m.data();
    const double* m = w.mass_kg.data();
    const int* mat = w.material.data();
    int* count = w.count_contacts ? w.contact_count.data() : nullptr;
    if (count) {
#pragma omp for schedule(static)
      for (int i = 0; i < n; ++i) count[i] = 0;
    }
    ContactHistory no_history;  // what the laws get where none is kept

    // What the loop keeps of one touching contact, pair or wall (partner: particle index,
    // or -1 - wall), whichever path evaluated it: the history's overlap, the tallies, the
    // worst overlap (speed_m_s asked only for a new worst), a's force and torque, the
    // contact counts. The scalar and the batched path both come here, in contact order.
    auto record = [&](int i, int partner, ContactHistory& h, double overlap_m, double ratio,
                      auto speed_m_s, double normal_J, double friction_work_J,
                      double friction_spring_change_J, double rolling_J, const Vec3& force_on_a_N,
                      const Vec3& torque_on_a_Nm) __attribute__((always_inline)) {
      if constexpr (kHistory) {
        h.overlap_m = overlap_m;
        h.active = true;
      }
      my.normal += normal_J;
      my.friction_work += friction_work_J;
      my.friction_spring_change += friction_spring_change_J;
      my.rolling += rolling_J;
      if (ratio > my.worst_ratio) {
        my.worst_ratio = ratio;
        my.worst_particle = i;
        my.worst_partner = partner;
        my.worst_speed = speed_m_s();
      }
      f[i] += force_on_a_N;
      if constexpr (kRotation) t[i] += torque_on_a_Nm;
      if (count) {
#pragma omp atomic
        ++count[i];
        if (partner >= 0) {
#pragma omp atomic
          ++count[partner];
        }
      }
    };
    // One touching contact evaluated on its own: the laws, the event log, then record.
    // Returns what the loop applies to the bodies.
    auto touch = [&](int i, int partner, const PairConstants& p, ContactKinematics& c,
                     ContactHistory& h) __attribute__((always_inline)) {
      const ContactForce cf = evaluate_contact<Model>(p, c, h, dt);
      if constexpr (kEvents) {
        track_event(w, h, i, partner >= 0 ? partner : -1, partner >= 0 ? -1 : -1 - partner,
                    c.overlap_m, cf.normal_force_N, dt);
      }
      record(
          i, partner, h, c.overlap_m,
          c.overlap_m / std::min(c.arm_a_m, partner >= 0 ? c.arm_b_m : c.arm_a_m),
          [&] { return c.relative_velocity_m_s.norm(); }, cf.dissipated_normal_J,
          cf.friction_work_J, cf.friction_spring_change_J, cf.dissipated_rolling_J, cf.force_on_a_N,
          cf.torque_on_a_Nm);
      return cf;
    };
    // A contact that does not touch this step. One that touched last step opens: its
    // history is cleared, and the energy its spring held is released, counted as
    // friction's (the budget measured it as stored).
    auto apart = [&](int i, int partner, double overlap, ContactHistory& h, const PairConstants& p,
                     auto sqrt_R_star) __attribute__((always_inline)) {
      if constexpr (Model::needs_history) {
        if (h.active) my.friction_spring_change -= Friction::stored_J(p, sqrt_R_star(), h);
      }
      if constexpr (kEvents) {
        separated(w, h, i, partner >= 0 ? partner : -1, partner >= 0 ? -1 : -1 - partner, overlap,
                  dt);
      } else if constexpr (kHistory) {
        if (h.active) h = ContactHistory{};
      }
    };

    // The pairs of row i, one contact at a time.
    auto pair_row = [&](int i) __attribute__((always_inline)) {
      const Vec3 xi = x[i];
      const double ri = r[i];
      for (int k = start[i]; k < start[i + 1]; ++k) {
        const int j = nb[k];
        ContactHistory& h = kHistory ? hist[k] : no_history;
        const Vec3 d = x[j] - xi;
        const double dist2 = d.squaredNorm();
        const double rsum = ri + r[j];
        if (dist2 >= rsum * rsum) {
          apart(i, j, kEvents ? rsum - std::sqrt(dist2) : 0.0, h, w.pair[mat[i] * M + mat[j]], [&] {
            return w.uniform_particles ? w.uniform_pair_scale.sqrt_R_star
                                       : std::sqrt(ri * r[j] / rsum);
          });
          continue;
        }
        const double dist = std::sqrt(dist2);
        ContactKinematics c;
        c.normal = d / dist;
        c.overlap_m = rsum - dist;
        c.arm_a_m = ri;
        c.arm_b_m = r[j];
        c.relative_velocity_m_s = v[i] - v[j];
        if constexpr (kRotation) {
          c.relative_velocity_m_s += (ri * om[i] + r[j] * om[j]).cross(c.normal);
          c.relative_angular_velocity_rad_s = om[i] - om[j];
        }
        if constexpr (Model::rolling::enabled)
          c.inv_inertia_sum = w.inv_inertia[i] + w.inv_inertia[j];
        ContactScale own;
        if (w.uniform_particles) {
          c.scale = &w.uniform_pair_scale;
        } else {
          own = ContactScale::of(ri * r[j] / rsum, m[i] * m[j] / (m[i] + m[j]));
          c.scale = &own;
        }
        const ContactForce cf = touch(i, j, w.pair[mat[i] * M + mat[j]], c, h);
        Vec3* fj = j < i_end ? f : f_over;
        fj[j] -= cf.force_on_a_N;
        if constexpr (kRotation) (j < i_end ? t : t_over)[j] += cf.torque_on_b_Nm;
      }
    };
    // Wall wi of row i.
    auto wall_contact = [&](int i, int wi) __attribute__((always_inline)) {
      const Vec3 xi = x[i];
      const double ri = r[i];
      const Wall& wall = w.walls[wi];
      ContactHistory& h = kHistory ? w.wall_history[wi][i] : no_history;
      const bool exact_gap = kEvents || (kHistory && h.active);
      const WallGap gap = wall_gap(wall, xi, ri, w.link_z_m, exact_gap);
      if (gap.overlap_m <= 0) {
        apart(i, -1 - wi, gap.overlap_m, h, w.wall_pair[wi * M + mat[i]], [&] {
          return w.uniform_particles ? w.uniform_wall_scale[wi].sqrt_R_star
                                     : std::sqrt(wall_contact_radius_m(wall, ri));
        });
        return;
      }
      ContactKinematics c;
      c.normal = gap.normal;
      c.overlap_m = gap.overlap_m;
      c.arm_a_m = ri;
      c.arm_b_m = 0;
      const Vec3 wall_velocity = w.wall_velocity(wall);
      c.relative_velocity_m_s = v[i] - wall_velocity;
      if constexpr (kRotation) {
        c.relative_velocity_m_s += (ri * om[i]).cross(c.normal);
        c.relative_angular_velocity_rad_s = om[i];
      }
      if constexpr (Model::rolling::enabled) c.inv_inertia_sum = w.inv_inertia[i];
      // The bore: Hertz's non-conformal contact with both principal curvatures.
      ContactScale own;
      if (w.uniform_particles) {
        c.scale = &w.uniform_wall_scale[wi];
      } else {
        own = ContactScale::of(wall_contact_radius_m(wall, ri), m[i]);
        c.scale = &own;
      }
      const ContactForce cf = touch(i, -1 - wi, w.wall_pair[wi * M + mat[i]], c, h);
      my.wall_force[wi] -= cf.force_on_a_N;
      my.link_work += cf.force_on_a_N.dot(wall_velocity) * dt;
    };
    // The walls of row i.
    auto wall_row = [&](int i) __attribute__((always_inline)) {
      for (int wi = 0; wi < nwalls; ++wi) wall_contact(i, wi);
    };
    // The walls of rows [lo, hi) of a uniform bed, in wall_row's order. Most granules
    // touch no wall, so each wall's gap is first screened for a chunk of rows in a loop
    // the compiler vectorises; wall_contact then runs only where the screen says the
    // granule may touch or where its contact was active last step (it may open). The
    // screen is conservative by a margin far above rounding (1e-9 of the radius for a
    // plane, of the free radius squared for the bore): whether a contact touches is decided
    // by wall_contact's own test, as without the screen, so the results are the same to
    // the bit. Without the screen a granule's three wall tests
    // were about 7 % of its step on the reference bed (docs/performance.md).
    constexpr int kScreenRows = 64, kScreenWalls = 4;
    auto wall_rows = [&](int lo, int hi, double radius_m) {
      if (nwalls > kScreenWalls) {
        for (int i = lo; i < hi; ++i) wall_row(i);
        return;
      }
      const double* xd = x[0].data();
      alignas(64) unsigned char near[kScreenWalls][kScreenRows];
      for (int c0 = lo; c0 < hi; c0 += kScreenRows) {
        const int rows = std::min(kScreenRows, hi - c0);
        for (int wi = 0; wi < nwalls; ++wi) {
          const Wall& wall = w.walls[wi];
          const double nx = wall.normal.x(), ny = wall.normal.y(), nz = wall.normal.z();
          const double px = wall.point_m.x(), py = wall.point_m.y(),
                       pz = wall.point_m.z() +
                            (wall.moves_with_link && wall.shape == WallShape::plane ? w.link_z_m
                                                                                    : 0.0);
          unsigned char* out = near[wi];
          const double* xr = xd + 3 * static_cast<long>(c0);
          if (wall.shape == WallShape::plane) {
            // overlap = r - (x - p).n; near: above -1e-9 r
            const double limit = -1e-9 * radius_m;
            for (int c = 0; c < rows; ++c) {
              const double s = radius_m - ((xr[3 * c] - px) * nx + (xr[3 * c + 1] - py) * ny +
                                           (xr[3 * c + 2] - pz) * nz);
              out[c] = s > limit;
            }
          } else {
            // |radial|^2 against the free radius squared, less a margin
            const double free_radius = wall.radius_m - radius_m;
            const double limit2 = free_radius > 0 ? free_radius * free_radius * (1 - 1e-9) : -1.0;
            for (int c = 0; c < rows; ++c) {
              const double rx = xr[3 * c] - px, ry = xr[3 * c + 1] - py, rz = xr[3 * c + 2] - pz;
              const double a = rx * nx + ry * ny + rz * nz;
              const double qx = rx - a * nx, qy = ry - a * ny, qz = rz - a * nz;
              out[c] = qx * qx + qy * qy + qz * qz > limit2;
            }
          }
        }
        for (int c = 0; c < rows; ++c) {
          const int i = c0 + c;
          for (int wi = 0; wi < nwalls; ++wi) {
            bool visit = near[wi][c];
            if constexpr (kHistory) visit = visit || w.wall_history[wi][i].active;
            if (visit) wall_contact(i, wi);
          }
        }
      }
    };

#pragma omp barrier
    if (batched) {
      // Rows [row_lo, i) have their touching pairs in the batch. Each flush evaluates
      // them, applies the forces contact by contact in list order, then the walls of
      // those rows: every body's force is summed in the scalar loop's order.
      PairBatch& q = w.pair_batch_[tid];
      q.count = 0;
      int row_lo = i_begin;
      const double r0 = r[0];  // batched beds are uniform: every granule has this radius
      const double rsum = 2 * r0;
      const PairConstants& p = w.pair[0];
      auto flush = [&](int row_hi) {
        if constexpr (kBatchable) {
          evaluate_batch<Model>(q, p, w.uniform_pair_scale, r0, dt);
          // What record() does for one contact, written out for the batch with the
          // tallies in locals and the arrays' pointers held (through the lambdas'
          // captures each was reloaded after every store): the same sums in the same
          // order, so the results are bit-identical to record()'s.
          double normal = my.normal, work = my.friction_work, spring = my.friction_spring_change;
          double worst = my.worst_ratio;
          Vec3* const fa = f;
          Vec3* const fb = f_over;
          Vec3* const ta = t;
          Vec3* const tb = t_over;
          const int own_end = i_end;
          const int cnt = q.count;
          for (int c = 0; c < cnt; ++c) {
            const int i = q.a[c], j = q.b[c];
            if constexpr (kHistory) {
              ContactHistory& h = hist[q.slot[c]];
              if constexpr (Model::friction::enabled) {
                h.tangential_displacement_m = Vec3(q.xix[c], q.xiy[c], q.xiz[c]);
              }
              h.overlap_m = q.overlap[c];
              h.active = true;
            }
            normal += q.normal_J[c];
            work += q.work_J[c];
            spring += q.spring_change_J[c];
            if (q.overlap_ratio[c] > worst) {
              worst = q.overlap_ratio[c];
              my.worst_particle = i;
              my.worst_partner = j;
              my.worst_speed = Vec3(q.vx[c], q.vy[c], q.vz[c]).norm();
            }
            const Vec3 force(q.fx[c], q.fy[c], q.fz[c]);
            fa[i] += force;
            (j < own_end ? fa : fb)[j] -= force;
            if constexpr (kRotation) {
              const Vec3 torque(q.tx[c], q.ty[c], q.tz[c]);
              ta[i] += torque;
              (j < own_end ? ta : tb)[j] += torque;
            }
            if (count) {
#pragma omp atomic
              ++count[i];
#pragma omp atomic
              ++count[j];
            }
          }
          my.normal = normal;
          my.friction_work = work;
          my.friction_spring_change = spring;
          my.worst_ratio = worst;
        }
        q.count = 0;
        wall_rows(row_lo, row_hi, r0);
        row_lo = row_hi;
      };
      for (int i = i_begin; i < i_end; ++i) {
        const int len = start[i + 1] - start[i];
        if (q.count + len > PairBatch::kCapacity) flush(i);
        if (len > PairBatch::kCapacity) {
          // A row longer than a batch (a wide skin): one contact at a time.
          pair_row(i);
          wall_row(i);
          row_lo = i + 1;
          continue;
        }
        // The row's slots gathered with the batch's count in a register (q.count in
        // memory would be reloaded after every store into the batch) and the row's own
        // values and the history pointer held locally. Branch-free versions of this scan
        // measured slower (docs/performance.md "Levers measured one by one").
        const Vec3 xi = x[i];
        const Vec3 vi = v[i];
        const Vec3 spin_i = r0 * om[i];
        int cnt = q.count;
        const int k_end = start[i + 1];
        ContactHistory* const row_hist = hist;
        for (int k = start[i]; k < k_end; ++k) {
          const int j = nb[k];
          const Vec3 d = x[j] - xi;
          const double dist2 = d.squaredNorm();
          if (dist2 >= rsum * rsum) {
            if constexpr (kHistory) {
              apart(i, j, 0.0, row_hist[k], p, [&] { return w.uniform_pair_scale.sqrt_R_star; });
            }
            continue;
          }
          const int c = cnt++;
          q.slot[c] = k;
          q.a[c] = i;
          q.b[c] = j;
          q.dx[c] = d.x();
          q.dy[c] = d.y();
          q.dz[c] = d.z();
          q.dist2[c] = dist2;
          const Vec3 dv = vi - v[j];
          q.vx[c] = dv.x();
          q.vy[c] = dv.y();
          q.vz[c] = dv.z();
          if constexpr (kRotation) {
            const Vec3 spin = spin_i + r0 * om[j];
            q.wx[c] = spin.x();
            q.wy[c] = spin.y();
            q.wz[c] = spin.z();
          }
          if constexpr (kHistory) {
            const ContactHistory& h = row_hist[k];
            q.xix[c] = h.tangential_displacement_m.x();
            q.xiy[c] = h.tangential_displacement_m.y();
            q.xiz[c] = h.tangential_displacement_m.z();
            q.prev_overlap[c] = h.overlap_m;
          }
        }
        q.count = cnt;
      }
      flush(i_end);
    } else {
      for (int i = i_begin; i < i_end; ++i) {
        pair_row(i);
        wall_row(i);
      }
    }

#pragma omp barrier
    // Add the overflow of the lower blocks into this block, lowest thread first.
    for (int k = 0; k < tid; ++k) {
      const int lo = std::max(i_begin, begin[k + 1]), hi = std::min(i_end, reach[k]);
      for (int i = lo; i < hi; ++i) {
        f[i] += w.thread_force_[k][i];
        if constexpr (kRotation) t[i] += w.thread_torque_[k][i];
      }
    }
  });

  tally.wall_force_N.assign(nwalls, Vec3::Zero());
  for (const ThreadTally& p : partial) {
    tally.dissipated_normal_J += p.normal;
    tally.friction_work_J += p.friction_work;
    tally.friction_spring_change_J += p.friction_spring_change;
    tally.dissipated_rolling_J += p.rolling;
    tally.link_work_J += p.link_work;
    for (int k = 0; k < nwalls; ++k) tally.wall_force_N[k] += p.wall_force[k];
    if (p.worst_ratio > tally.worst_overlap_ratio) {
      tally.worst_overlap_ratio = p.worst_ratio;
      tally.worst_particle = p.worst_particle;
      tally.worst_partner = p.worst_partner;
      tally.worst_speed_m_s = p.worst_speed;
    }
  }
}

using ForceFunction = void (*)(World&, double, StepTally&);

// The instantiation a runtime scene runs: one per set of laws it enables, generated from
// the lists of contact/laws.hpp.
template <bool kEvents>
ForceFunction pick_model(const World& w) {
  return with_chosen_model(w.law_choice(), []<class Model>() -> ForceFunction {
    return compute_forces_impl<Model, kEvents>;
  });
}

std::string describe_partner(const World& w, int partner) {
  if (partner >= 0) return "particle " + std::to_string(partner);
  return "wall '" + w.walls[-1 - partner].name + "'";
}

}  // namespace

void World::update_partition() {
  if (partition_builds_ == neighbours.builds() &&
      static_cast<int>(block_begin_.size()) == threads + 1) {
    return;
  }
  partition_builds_ = neighbours.builds();
  const int n = size();
  block_begin_.assign(threads + 1, n);
  block_reach_.assign(threads, n);
  const auto& start = neighbours.start();
  const auto& nb = neighbours.neighbour();
  for (int t = 0; t < threads; ++t) {
    block_begin_[t] = static_cast<int>(static_cast<long>(n) * t / threads);
  }
  for (int t = 0; t < threads; ++t) {
    int far = block_begin_[t + 1];
    for (int i = block_begin_[t]; i < block_begin_[t + 1]; ++i) {
      if (start[i + 1] > start[i]) far = std::max(far, nb[start[i + 1] - 1] + 1);
    }
    block_reach_[t] = far;
  }
}

void World::compute_forces(double dt_s, StepTally& tally) {
  if (track_events) threads = 1;  // the event log is written in order
  if (keeps_history() != neighbours.keeps_history()) {
    // effects or event tracking changed after finalise(): histories start afresh.
    allocate_history();
    neighbours.update(position_m, radius_m, skin_m);
  }
  const ForceFunction fn = track_events ? pick_model<true>(*this) : pick_model<false>(*this);
  fn(*this, dt_s, tally);
  if (tally.worst_overlap_ratio > max_overlap_fraction || !std::isfinite(tally.link_work_J)) {
    std::ostringstream msg;
    msg.precision(6);
    if (!std::isfinite(tally.link_work_J)) {
      msg << "t = " << time_s << " s (step " << step
          << "): a contact force is not finite; likely cause: the time step is too large "
             "for the contact stiffness or a particle started inside another";
    } else {
      msg << "t = " << time_s << " s (step " << step << "): particle " << tally.worst_particle
          << " overlaps " << describe_partner(*this, tally.worst_partner) << " by "
          << tally.worst_overlap_ratio << " of its radius (limit " << max_overlap_fraction
          << ", numerics.max_overlap_fraction) at relative speed " << tally.worst_speed_m_s
          << " m/s; likely cause: the time step is too large for this impact speed "
             "(try numerics.time_step_s = \"auto\" or a smaller step), or particles were "
             "placed overlapping";
    }
    throw Error(ErrorKind::failed, "", msg.str());
  }
}

double World::kinetic_energy_J() const {
  double e = 0;
  for (int i = 0; i < size(); ++i) {
    e += 0.5 * mass_kg[i] * velocity_m_s[i].squaredNorm();
    if (effects.rotation) e += 0.5 / inv_inertia[i] * angular_velocity_rad_s[i].squaredNorm();
  }
  return e;
}

double World::potential_energy_J() const {
  if (!effects.gravity) return 0;
  double e = 0;
  for (int i = 0; i < size(); ++i) e -= mass_kg[i] * gravity_m_s2.dot(position_m[i]);
  return e;
}

double World::elastic_energy_J() const {
  // The stored energy of the scene's normal law (and tangential spring).
  const auto stored = with_chosen(NormalLaws{}, law_choice(), []<class Normal>() {
    return &contact_energy_J<Normal>;
  });
  double e = 0;
  const auto& start = neighbours.start();
  const auto& nb = neighbours.neighbour();
  const bool history = effects.friction && neighbours.keeps_history();
  const ContactHistory* hist = history ? neighbours.history().data() : nullptr;
  const int M = material_count;
  for (int i = 0; i < size() && !start.empty(); ++i) {
    for (int k = start[i]; k < start[i + 1]; ++k) {
      const int j = nb[k];
      if (history && !hist[k].active) continue;
      const double overlap = radius_m[i] + radius_m[j] - (position_m[j] - position_m[i]).norm();
      if (overlap <= 0) continue;
      const double R_star = radius_m[i] * radius_m[j] / (radius_m[i] + radius_m[j]);
      const double m_star = mass_kg[i] * mass_kg[j] / (mass_kg[i] + mass_kg[j]);
      e += stored(pair[material[i] * M + material[j]], ContactScale::of(R_star, m_star), overlap,
                  history ? &hist[k] : nullptr);
    }
  }
  const bool wall_history_kept = effects.friction && wall_history.size() == walls.size();
  for (std::size_t wi = 0; wi < walls.size(); ++wi) {
    for (int i = 0; i < size(); ++i) {
      const ContactHistory* h = wall_history_kept ? &wall_history[wi][i] : nullptr;
      if (h && !h->active) continue;
      const double overlap =
          wall_gap(walls[wi], position_m[i], radius_m[i], link_z_m, false).overlap_m;
      if (overlap <= 0) continue;
      e += stored(wall_pair[wi * M + material[i]],
                  ContactScale::of(wall_contact_radius_m(walls[wi], radius_m[i]), mass_kg[i]),
                  overlap, h);
    }
  }
  return e;
}

}  // namespace granudamp
