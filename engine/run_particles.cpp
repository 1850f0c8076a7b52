// Particle scenes: explicit spheres and plane walls, no link, no packing (verification).
#include <cmath>
#include <map>

#include "error.hpp"
#include "run_setup.hpp"

namespace granudamp {

PairConstants particle_pair_constants(const ParticleScene& s, const std::string& a,
                                      const std::string& b) {
  const Material& ma = s.materials.at(a);
  const Material& mb = s.materials.at(b);
  const PairSpec* spec = nullptr;
  for (const PairSpec& p : s.pairs) {
    if ((p.a == a && p.b == b) || (p.a == b && p.b == a)) spec = &p;
  }
  double alpha;
  if (spec && spec->restitution) {
    alpha = restitution_alpha(*spec->restitution, s.contact);
  } else if (ma.restitution && mb.restitution) {
    alpha = restitution_alpha(std::sqrt(*ma.restitution * *mb.restitution), s.contact);
  } else {
    alpha = 0.5 * (material_alpha(ma, s.contact) + material_alpha(mb, s.contact));
  }
  const double friction = spec && spec->friction ? *spec->friction
                                                 : std::sqrt(ma.friction * mb.friction);
  const double rolling = spec && spec->rolling_friction
                             ? *spec->rolling_friction
                             : std::sqrt(ma.rolling_friction * mb.rolling_friction);
  return with_scene_laws(make_pair_constants(ma.youngs_modulus_Pa, ma.poisson_ratio,
                                             mb.youngs_modulus_Pa, mb.poisson_ratio, alpha,
                                             friction, rolling),
                         s.contact);
}

ParticleResult run_particles(const ParticleScene& s, const RunOptions& options) {
  RunClock clock(options);
  ParticleResult result;
  RunStats& stats = result.stats;
  const TimeStepBounds bounds = time_step_bounds(s);
  const double dt = choose_time_step(s.numerics, bounds, stats);

  World w;
  w.effects = s.effects;
  w.contact = s.contact;
  w.max_overlap_fraction = s.numerics.max_overlap_fraction;
  w.track_events = true;
  std::map<std::string, int> index;
  std::vector<std::string> names;
  for (const auto& [name, m] : s.materials) {
    index[name] = static_cast<int>(names.size());
    names.push_back(name);
  }
  w.material_count = static_cast<int>(names.size());
  for (const std::string& a : names) {
    for (const std::string& b : names) w.pair.push_back(particle_pair_constants(s, a, b));
  }
  double max_d = 0;
  for (std::size_t k = 0; k < s.particles.size(); ++k) {
    const ParticleSpec& p = s.particles[k];
    w.add_particle(p.position_m, p.velocity_m_s, s.effects.rotation ? p.angular_velocity_rad_s : Vec3::Zero(),
                   p.diameter_m / 2, s.materials.at(p.material).density_kg_m3, index.at(p.material));
    max_d = std::max(max_d, p.diameter_m);
  }
  for (std::size_t k = 0; k < s.walls.size(); ++k) {
    Wall wall;
    wall.shape = WallShape::plane;
    wall.point_m = s.walls[k].point_m;
    wall.normal = s.walls[k].normal.normalized();
    wall.name = "walls/" + std::to_string(k);
    w.walls.push_back(wall);
    for (const std::string& m : names) w.wall_pair.push_back(particle_pair_constants(s, m, s.walls[k].material));
  }
  w.skin_m = s.numerics.skin_fraction * max_d;
  w.threads = 1;
  w.finalise();

  LinkOscillator no_link;
  Stepper stepper(w, no_link, s.numerics.integrator, dt);
  stepper.initialise();
  const long steps = std::max(1L, std::lround(s.numerics.duration_s / dt));
  double next_snapshot = 0;
  auto snapshot = [&] {
    if (!options.on_snapshot || w.time_s + 0.5 * dt < next_snapshot) return;
    next_snapshot += s.output.sample_interval_s;
    Snapshot snap{w.time_s, "run", &w.position_m, &w.velocity_m_s, &w.radius_m, &w.contact_count};
    options.on_snapshot(snap);
  };
  w.count_contacts = static_cast<bool>(options.on_snapshot);
  snapshot();
  for (long k = 0; k < steps; ++k) {
    stepper.step();
    for (int i = 0; i < w.size(); ++i) {
      if (!w.position_m[i].allFinite() || !w.velocity_m_s[i].allFinite()) {
        throw Error(ErrorKind::failed, "", "t = " + number_text(w.time_s) + " s (step " + std::to_string(w.step) +
                            "): particle " + std::to_string(i) +
                            " has a non-finite position or velocity; likely cause: a time step "
                            "above the stability bound (" + number_text(bounds.stability_bound_s) + " s)");
      }
    }
    snapshot();
    const double done = static_cast<double>(k) / static_cast<double>(steps);
    clock.tick(k, "run", done, w.time_s, done);
  }

  for (int i = 0; i < w.size(); ++i) {
    result.particles.push_back({w.position_m[i], w.velocity_m_s[i], w.angular_velocity_rad_s[i]});
  }
  result.contacts = w.events;
  for (ContactEvent& e : result.contacts) {
    if (!e.ended) e.duration_s = w.time_s - e.start_s;
  }
  result.energy = stepper.energy().finish(w, stepper.synchronised());
  stats.time_step_s = dt;
  stats.steps = steps;
  stats.simulated_time_s = w.time_s;
  stats.wall_time_s = clock.elapsed_s();
  stats.particle_steps_per_s = stats.wall_time_s > 0 ? static_cast<double>(w.size()) * static_cast<double>(steps) / stats.wall_time_s : 0;
  stats.threads = w.threads;
  stats.neighbour_rebuilds = w.neighbours.builds();
  stats.effects = s.effects;
  return result;
}

}  // namespace granudamp
