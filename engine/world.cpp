#include "world.hpp"

#include <omp.h>

#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <sstream>

#include "error.hpp"

namespace granudamp {

void World::add_particle(const Vec3& x, const Vec3& v, const Vec3& w, double radius,
                         double density, int material_index) {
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

void World::finalise() {
  wall_history.assign(walls.size(), std::vector<ContactHistory>(position_m.size()));
  threads = std::max(1, threads);
  thread_force_.assign(threads, std::vector<Vec3>(position_m.size(), Vec3::Zero()));
  thread_torque_.assign(threads, std::vector<Vec3>(position_m.size(), Vec3::Zero()));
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
  if (wall.shape == WallShape::plane) return r_m;
  const double axial = r_m;                                       // 1/R' = 1/r + 0
  const double around = 1.0 / (1.0 / r_m - 1.0 / wall.radius_m);  // 1/R'' = 1/r - 1/R
  const double f2 = 1.0 - std::pow(std::pow(around / axial, 0.0684) - 1.0, 1.531);
  return std::sqrt(axial * around) / (f2 * f2 * f2);
}

namespace {

// Per-thread partial tallies, combined in thread order so results are bit-identical for
// a given thread count.
struct ThreadTally {
  double normal = 0, friction = 0, rolling = 0, link_work = 0;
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

template <class Model, bool kEvents>
void compute_forces_impl(World& w, double dt, StepTally& tally) {
  const int n = w.size();
  const int threads = w.threads;
  const auto& start = w.neighbours.start();
  const auto& nb = w.neighbours.neighbour();
  auto& hist = w.neighbours.history();
  const int nwalls = static_cast<int>(w.walls.size());
  std::vector<ThreadTally> partial(threads);
  const int M = w.material_count;

  // Each thread owns a contiguous block of particles [begin, end) and writes their
  // forces directly; a pair (i, j > i) whose j lies past the block goes to the thread's
  // overflow buffer, which covers [end, reach). Granules are sorted along the tube axis,
  // so the overflow is a thin slice; it is added in a fixed order afterwards.
  w.update_partition();
  const std::vector<int>& begin = w.block_begin_;
  const std::vector<int>& reach = w.block_reach_;
#pragma omp parallel num_threads(threads)
  {
    const int tid = omp_get_thread_num();
    const int i_begin = begin[tid], i_end = begin[tid + 1], i_reach = reach[tid];
    Vec3* f = w.force_N.data();
    Vec3* t = w.torque_Nm.data();
    Vec3* f_over = w.thread_force_[tid].data();
    Vec3* t_over = w.thread_torque_[tid].data();
    for (int i = i_begin; i < i_end; ++i) {
      f[i].setZero();
      t[i].setZero();
    }
    for (int i = i_end; i < i_reach; ++i) {
      f_over[i].setZero();
      t_over[i].setZero();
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

#pragma omp barrier
    for (int i = i_begin; i < i_end; ++i) {
      const Vec3 xi = x[i];
      const double ri = r[i];
      for (int k = start[i]; k < start[i + 1]; ++k) {
        const int j = nb[k];
        ContactHistory& h = hist[k];
        const Vec3 d = x[j] - xi;
        const double dist2 = d.squaredNorm();
        const double rsum = ri + r[j];
        if (dist2 >= rsum * rsum) {
          if constexpr (kEvents) {
            separated(w, h, i, j, -1, rsum - std::sqrt(dist2), dt);
          } else if (h.active) {
            h = ContactHistory{};
          }
          continue;
        }
        const double dist = std::sqrt(dist2);
        ContactKinematics c;
        c.normal = d / dist;
        c.overlap_m = rsum - dist;
        c.arm_a_m = ri;
        c.arm_b_m = r[j];
        c.relative_velocity_m_s = v[i] - v[j];
        if constexpr (Model::needs_rotation) {
          c.relative_velocity_m_s += (ri * om[i] + r[j] * om[j]).cross(c.normal);
          c.relative_angular_velocity_rad_s = om[i] - om[j];
        }
        if constexpr (Model::rolling::enabled)
          c.inv_inertia_sum = w.inv_inertia[i] + w.inv_inertia[j];
        if (w.uniform_particles) {
          w.uniform_pair_scale.apply(c);
        } else {
          ContactScale::of(ri * r[j] / rsum, m[i] * m[j] / (m[i] + m[j])).apply(c);
        }
        const ContactForce cf =
            evaluate_contact<Model>(w.pair[mat[i] * M + mat[j]], c, h, dt);
        if constexpr (kEvents) track_event(w, h, i, j, -1, c.overlap_m, cf.normal_force_N, dt);
        h.overlap_m = c.overlap_m;
        h.active = true;
        f[i] += cf.force_on_a_N;
        t[i] += cf.torque_on_a_Nm;
        if (j < i_end) {
          f[j] -= cf.force_on_a_N;
          t[j] += cf.torque_on_b_Nm;
        } else {
          f_over[j] -= cf.force_on_a_N;
          t_over[j] += cf.torque_on_b_Nm;
        }
        my.normal += cf.dissipated_normal_J;
        my.friction += cf.dissipated_friction_J;
        my.rolling += cf.dissipated_rolling_J;
        const double ratio = c.overlap_m / std::min(ri, r[j]);
        if (ratio > my.worst_ratio) {
          my.worst_ratio = ratio;
          my.worst_particle = i;
          my.worst_partner = j;
          my.worst_speed = c.relative_velocity_m_s.norm();
        }
        if (count) {
#pragma omp atomic
          ++count[i];
#pragma omp atomic
          ++count[j];
        }
      }
      for (int wi = 0; wi < nwalls; ++wi) {
        const Wall& wall = w.walls[wi];
        ContactHistory& h = w.wall_history[wi][i];
        ContactKinematics c;
        double overlap;
        if (wall.shape == WallShape::plane) {
          Vec3 p = wall.point_m;
          if (wall.moves_with_link) p.z() += w.link_z_m;
          const double gap = (xi - p).dot(wall.normal);
          overlap = ri - gap;
          c.normal = -wall.normal;
        } else {
          const Vec3 rel = xi - wall.point_m;
          const Vec3 radial = rel - rel.dot(wall.normal) * wall.normal;
          const double rho2 = radial.squaredNorm();
          const double free_radius = wall.radius_m - ri;
          if (rho2 <= free_radius * free_radius && !h.active && !kEvents) continue;
          const double rho = std::sqrt(rho2);
          overlap = rho + ri - wall.radius_m;
          c.normal = rho > 0 ? Vec3(radial / rho) : Vec3::UnitX();
        }
        if (overlap <= 0) {
          if constexpr (kEvents) {
            separated(w, h, i, -1, wi, overlap, dt);
          } else if (h.active) {
            h = ContactHistory{};
          }
          continue;
        }
        c.overlap_m = overlap;
        c.arm_a_m = ri;
        c.arm_b_m = 0;
        c.relative_velocity_m_s = v[i] - w.wall_velocity(wall);
        if constexpr (Model::needs_rotation) {
          c.relative_velocity_m_s += (ri * om[i]).cross(c.normal);
          c.relative_angular_velocity_rad_s = om[i];
        }
        if constexpr (Model::rolling::enabled) c.inv_inertia_sum = w.inv_inertia[i];
        // The bore: Hertz's non-conformal contact with both principal curvatures.
        if (w.uniform_particles) {
          w.uniform_wall_scale[wi].apply(c);
        } else {
          ContactScale::of(wall_contact_radius_m(wall, ri), m[i]).apply(c);
        }
        const ContactForce cf =
            evaluate_contact<Model>(w.wall_pair[wi * M + mat[i]], c, h, dt);
        if constexpr (kEvents) track_event(w, h, i, -1, wi, overlap, cf.normal_force_N, dt);
        h.overlap_m = overlap;
        h.active = true;
        f[i] += cf.force_on_a_N;
        t[i] += cf.torque_on_a_Nm;
        my.wall_force[wi] -= cf.force_on_a_N;
        my.link_work += cf.force_on_a_N.dot(w.wall_velocity(wall)) * dt;
        my.normal += cf.dissipated_normal_J;
        my.friction += cf.dissipated_friction_J;
        my.rolling += cf.dissipated_rolling_J;
        const double ratio = overlap / ri;
        if (ratio > my.worst_ratio) {
          my.worst_ratio = ratio;
          my.worst_particle = i;
          my.worst_partner = -1 - wi;
          my.worst_speed = c.relative_velocity_m_s.norm();
        }
        if (count) {
#pragma omp atomic
          ++count[i];
        }
      }
    }

#pragma omp barrier
    // Add the overflow of the lower blocks into this block, lowest thread first.
    for (int k = 0; k < tid; ++k) {
      const int lo = std::max(i_begin, begin[k + 1]), hi = std::min(i_end, reach[k]);
      for (int i = lo; i < hi; ++i) {
        f[i] += w.thread_force_[k][i];
        t[i] += w.thread_torque_[k][i];
      }
    }
  }

  tally.wall_force_N.assign(nwalls, Vec3::Zero());
  for (const ThreadTally& p : partial) {
    tally.dissipated_normal_J += p.normal;
    tally.dissipated_friction_J += p.friction;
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

template <class Damping, bool kEvents>
ForceFunction pick_tangential(const Effects& e) {
  if (e.friction && e.rolling_resistance)
    return compute_forces_impl<ContactModel<Damping, MindlinTangential, ConstantTorqueRolling>,
                               kEvents>;
  if (e.friction)
    return compute_forces_impl<ContactModel<Damping, MindlinTangential, NoRolling>, kEvents>;
  if (e.rolling_resistance)
    return compute_forces_impl<ContactModel<Damping, NoTangential, ConstantTorqueRolling>,
                               kEvents>;
  return compute_forces_impl<ContactModel<Damping, NoTangential, NoRolling>, kEvents>;
}

// The short list of instantiations a runtime scene chooses from.
template <bool kEvents>
ForceFunction pick_model(const World& w) {
  return w.normal_tension == NormalTension::clip ? pick_tangential<TsujiDamping<true>, kEvents>(w.effects)
                                                 : pick_tangential<TsujiDamping<false>, kEvents>(w.effects);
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
    throw Error("", msg.str());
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
  double e = 0;
  const auto& start = neighbours.start();
  const auto& nb = neighbours.neighbour();
  const auto& hist = neighbours.history();
  const int M = material_count;
  auto add = [&](const PairConstants& p, double R_star, double overlap, const ContactHistory& h) {
    const double k_n = HertzNormal::stiffness(p, R_star);
    e += HertzNormal::energy_J(k_n, overlap);
    if (effects.friction) {
      const double k_t = 8.0 * p.G_star_Pa * std::sqrt(R_star * overlap);
      e += 0.5 * k_t * h.tangential_displacement_m.squaredNorm();
    }
  };
  for (int i = 0; i < size() && !start.empty(); ++i) {
    for (int k = start[i]; k < start[i + 1]; ++k) {
      const int j = nb[k];
      if (!hist[k].active) continue;
      const double overlap = radius_m[i] + radius_m[j] - (position_m[j] - position_m[i]).norm();
      if (overlap <= 0) continue;
      add(pair[material[i] * M + material[j]], radius_m[i] * radius_m[j] / (radius_m[i] + radius_m[j]),
          overlap, hist[k]);
    }
  }
  for (std::size_t wi = 0; wi < walls.size(); ++wi) {
    for (int i = 0; i < size(); ++i) {
      const ContactHistory& h = wall_history[wi][i];
      if (!h.active) continue;
      add(wall_pair[wi * M + material[i]], wall_contact_radius_m(walls[wi], radius_m[i]),
          h.overlap_m, h);
    }
  }
  return e;
}

PairConstants make_pair_constants(double E1, double nu1, double E2, double nu2, double alpha,
                                  double friction, double rolling_friction) {
  PairConstants p;
  p.E_star_Pa = 1.0 / ((1 - nu1 * nu1) / E1 + (1 - nu2 * nu2) / E2);
  p.G_star_Pa = 1.0 / (2 * (2 - nu1) * (1 + nu1) / E1 + 2 * (2 - nu2) * (1 + nu2) / E2);
  p.alpha = alpha;
  p.friction = friction;
  p.rolling_friction = rolling_friction;
  p.sqrt_normal_coefficient = std::sqrt(4.0 / 3.0 * p.E_star_Pa);
  p.tangential_damping_ratio = std::sqrt(8.0 * p.G_star_Pa / (4.0 / 3.0 * p.E_star_Pa));
  return p;
}

double restitution_for_alpha(double alpha, NormalTension tension) {
  // Dimensionless impact (overlap x in units of (m* v^2/k_n)^(2/5), time in units of
  // that over v): x'' = -x^1.5 - alpha x^0.25 x', x(0) = 0, x'(0) = 1. RK4 with steps
  // graded towards tau = 0, where x^0.25 is singular in its derivative; the run ends
  // when the overlap closes (allow) or when the clipped force vanishes (clip: once zero
  // it cannot recover, so the separation speed is then final).
  const bool clip = tension == NormalTension::clip;
  auto accel = [&](double x, double u) {
    if (x <= 0) return 0.0;
    const double f = x * std::sqrt(x) + alpha * std::sqrt(std::sqrt(x)) * u;
    return clip ? -std::max(f, 0.0) : -f;
  };
  // Series start: x ~ tau, u ~ 1 - (4/5) alpha tau^(5/4) for tau << 1.
  double tau = 1e-10;
  double x = tau - alpha * (16.0 / 45.0) * std::pow(tau, 2.25);
  double u = 1 - 0.8 * alpha * std::pow(tau, 1.25);
  const double h_max = 1e-4;
  while (tau < 1e4) {
    const double h = std::min(h_max, 0.02 * tau);
    const double k1x = u, k1u = accel(x, u);
    const double k2x = u + 0.5 * h * k1u, k2u = accel(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
    const double k3x = u + 0.5 * h * k2u, k3u = accel(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
    const double k4x = u + h * k3u, k4u = accel(x + h * k3x, u + h * k3u);
    const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    tau += h;
    if (xn <= 0) {
      // Interpolate the speed at the instant the overlap closed.
      const double frac = x / (x - xn);
      return std::max(0.0, -(u + frac * (un - u)));
    }
    if (clip && un < 0) {
      const double f = xn * std::sqrt(xn) + alpha * std::sqrt(std::sqrt(xn)) * un;
      if (f <= 0) {
        const double f0 = x * std::sqrt(x) + alpha * std::sqrt(std::sqrt(x)) * u;
        const double frac = f0 > 0 ? f0 / (f0 - f) : 1.0;
        return -(u + frac * (un - u));
      }
    }
    x = xn;
    u = un;
  }
  return 0.0;  // the overlap never closes: fully plastic
}

double alpha_for_restitution(double restitution, NormalTension tension) {
  if (restitution >= 1.0) return 0.0;
  // Each answer costs some 60 impact integrations, and a run asks for the same few
  // several times (time-step bounds, each phase's world): remember them.
  static std::mutex mutex;
  static std::map<std::pair<double, NormalTension>, double> known;
  {
    const std::lock_guard lock(mutex);
    if (const auto it = known.find({restitution, tension}); it != known.end()) return it->second;
  }
  // restitution_for_alpha decreases monotonically in alpha: bisect.
  double lo = 0, hi = 1;
  while (restitution_for_alpha(hi, tension) > restitution && hi < 1e3) hi *= 2;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (restitution_for_alpha(mid, tension) > restitution ? lo : hi) = mid;
  }
  const double alpha = 0.5 * (lo + hi);
  const std::lock_guard lock(mutex);
  known.emplace(std::make_pair(restitution, tension), alpha);
  return alpha;
}

HertzImpact hertz_impact(double E_star_Pa, double R_star_m, double m_star_kg, double speed_m_s) {
  // Johnson, Contact Mechanics, sec. 11.4: delta_max = (15 m* v^2 / (16 E* sqrt R*))^(2/5),
  // duration = 2 (delta_max / v) * integral_0^1 (1 - x^(5/2))^(-1/2) dx.
  const double delta =
      std::pow(15.0 * m_star_kg * speed_m_s * speed_m_s / (16.0 * E_star_Pa * std::sqrt(R_star_m)),
               0.4);
  const double integral =
      0.4 * std::tgamma(0.4) * std::tgamma(0.5) / std::tgamma(0.9);  // B(2/5, 1/2) / (5/2)
  HertzImpact out;
  out.peak_overlap_m = delta;
  out.peak_force_N = 4.0 / 3.0 * E_star_Pa * std::sqrt(R_star_m) * delta * std::sqrt(delta);
  out.duration_s = 2.0 * delta / speed_m_s * integral;
  return out;
}

}  // namespace granudamp
