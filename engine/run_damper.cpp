// Damper scenes: the granule-filled link of the paper (docs/model.md).
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <optional>

#include "checkpoint_state.hpp"
#include "error.hpp"
#include "packing.hpp"
#include "rigid_mass.hpp"
#include "run_setup.hpp"
#include "steady_stop.hpp"
#include "uncertainty.hpp"
#include "thread_binding.hpp"

namespace granudamp {

double ExcitationSpec::angular_frequency_rad_s() const {
  return 2 * std::numbers::pi * frequency_Hz;
}

double ExcitationSpec::displacement_amplitude_m() const {
  // docs/model.md "Excitation": z2 = a sin(wt), a = A / w^2.
  if (amplitude_m) return *amplitude_m;
  const double w = angular_frequency_rad_s();
  return acceleration_m_s2.value_or(0.0) / (w * w);
}

double bare_transmissibility_dB(const LinkSpec& link, double frequency_Hz) {
  if (link.model == LinkModel::prescribed) return 0.0;
  const double w = 2 * std::numbers::pi * frequency_Hz;
  const double n = link.model == LinkModel::two_isolator ? 2.0 : 1.0;
  const std::complex<double> num(link.stiffness_N_per_m, link.damping_Ns_per_m * w);
  const std::complex<double> den(n * link.stiffness_N_per_m - link.mass_kg * w * w,
                                 n * link.damping_Ns_per_m * w);
  return 20 * std::log10(std::abs(num) / std::abs(den));
}

namespace {

constexpr int kSamplesPerPeriod = 64;
constexpr int kCheckEvery = 64;
constexpr int kParticlesPerThread = 500;  // steps between NaN / containment checks

const char* model_name(LinkModel m) {
  switch (m) {
    case LinkModel::base_excited: return "base-excited";
    case LinkModel::two_isolator: return "two-isolator";
    case LinkModel::prescribed: return "prescribed";
  }
  return "?";
}

// Granules inside the (moving) bore, finite values: else a SimulationError-style Error.
void check_state(const World& w, const LinkSpec& link, const TimeStepBounds& bounds) {
  const double R = 0.5 * link.inner_diameter_m;
  for (int i = 0; i < w.size(); ++i) {
    const Vec3& x = w.position_m[i];
    const std::string where = "t = " + number_text(w.time_s) + " s (step " + std::to_string(w.step) +
                              "): granule " + std::to_string(i);
    if (!x.allFinite() || !w.velocity_m_s[i].allFinite()) {
      throw Error(ErrorKind::failed, "", where + " has a non-finite position or velocity; likely cause: a time step "
                              "above the stability bound (" +
                              number_text(bounds.stability_bound_s) + " s)");
    }
    const double z = x.z() - w.link_z_m;
    if (std::hypot(x.x(), x.y()) > R || z < 0 || z > link.length_m) {
      throw Error(ErrorKind::failed, "", where + " left the link (r = " + number_text(std::hypot(x.x(), x.y())) +
                              " m, z - z1 = " + number_text(z) +
                              " m); likely cause: an impact faster than the time step resolves");
    }
  }
}

// Amplitude of z1 over whole drive cycles [begin, end) of the samples.
double window_amplitude(const Samples& s, std::size_t begin, std::size_t end, double omega) {
  const std::vector<double> t(s.t.begin() + begin, s.t.begin() + end);
  const std::vector<double> z(s.z1.begin() + begin, s.z1.begin() + end);
  return std::abs(fit_sinusoid(t, z, omega));
}

// The stop rule's level of the last `count` samples (SteadyStop::add_window): 20 log10 of
// the link amplitude in m, or on the prescribed rig of the granules' total force in N.
double stop_window_level_dB(const Samples& s, std::size_t count, double omega, LinkModel model) {
  const std::size_t end = s.t.size();
  if (model != LinkModel::prescribed) {
    return 20 * std::log10(window_amplitude(s, end - count, end, omega));
  }
  const std::vector<double> t(s.t.end() - count, s.t.end());
  std::vector<double> force(count);
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t j = end - count + i;
    force[i] = s.floor[j] + s.ceiling[j] + s.wall[j];
  }
  return 20 * std::log10(std::abs(fit_sinusoid(t, force, omega)));
}

// The granules' starting spheres: a packing file as it is, or the lattice / random
// sites the scene asks for; sorted along the tube axis, so each thread's block of
// granules touches only its neighbour blocks at a thin slice (World::compute_forces).
std::vector<Sphere> starting_spheres(const DamperScene& s, std::string& source,
                                     double& ceiling_z_m) {
  std::vector<Sphere> spheres;
  ceiling_z_m = s.link.length_m;
  check_end_cap_preload(s.granules);
  if (!s.granules.packing_file.empty()) {
    spheres = read_packing_file(s.granules.packing_file, s.link);
    source = s.granules.packing_file;
  } else if (s.granules.packing == PackingMethod::pressed) {
    PressedColumn column =
        pressed_column(s.link, s.granules.diameter_m, requested_granule_count(s));
    spheres = std::move(column.spheres);
    ceiling_z_m = column.column_length_m;
    source = packing_name(s.granules.packing);
  } else {
    spheres = packing_sites(s.link, s.granules.diameter_m, s.granules.packing, s.numerics.seed);
    spheres.resize(requested_granule_count(s.granules, static_cast<int>(spheres.size())));
    source = packing_name(s.granules.packing);
  }
  std::stable_sort(spheres.begin(), spheres.end(),
                   [](const Sphere& a, const Sphere& b) { return a.centre_m.z() < b.centre_m.z(); });
  return spheres;
}

// The link with its granules as a World: one granule material, the floor, ceiling and
// bore walls moving with the link.
void build_damper_world(const DamperScene& s, const SettledBed& bed, const RunOptions& options,
                        World& w) {
  const Material& g = s.granules.material;
  w.effects = s.effects;
  w.contact = s.contact;
  w.max_overlap_fraction = s.numerics.max_overlap_fraction;
  // Threads pay off only beyond a few hundred granules; below that the barriers cost
  // more than the work. The count is a function of the scene, so results stay
  // bit-identical for a given request.
  const int threads_asked = options.threads > 0 ? options.threads : omp_get_max_threads();
  w.threads = std::clamp(static_cast<int>(bed.radius_m.size()) / kParticlesPerThread, 1,
                         threads_asked);
  bind_threads_once(w.threads);
  const DamperPairConstants constants = damper_pair_constants(s);
  w.material_count = 1;
  w.pair.push_back(constants.granule);
  for (std::size_t i = 0; i < bed.radius_m.size(); ++i) {
    w.add_particle(bed.position_m[i], bed.velocity_m_s[i],
                   s.effects.rotation ? bed.angular_velocity_rad_s[i] : Vec3::Zero(),
                   bed.radius_m[i], g.density_kg_m3, 0);
  }
  Wall floor, ceiling, bore;
  floor.name = "floor";
  floor.normal = Vec3::UnitZ();
  ceiling.name = "ceiling";
  ceiling.point_m =
      Vec3(0, 0, bed.settle.ceiling_z_m > 0 ? bed.settle.ceiling_z_m : s.link.length_m);
  ceiling.normal = -Vec3::UnitZ();
  bore.name = "wall";
  bore.shape = WallShape::cylinder_inside;
  bore.normal = Vec3::UnitZ();
  bore.radius_m = 0.5 * s.link.inner_diameter_m;
  for (Wall* wall : {&floor, &ceiling, &bore}) {
    wall->moves_with_link = true;
    w.walls.push_back(*wall);
    w.wall_pair.push_back(constants.wall);
  }
  w.skin_m = s.numerics.skin_fraction * s.granules.diameter_m;
  w.count_contacts = static_cast<bool>(options.on_snapshot);
  w.time_s = bed.end_time_s;
  w.step = bed.steps;
  w.finalise();
  if (bed.contacts.empty() || !w.keeps_history()) return;
  // The bed's contact histories, onto the neighbour list built here from the same
  // positions (the first evaluation finds it valid and keeps it).
  w.neighbours.update(w.position_m, w.radius_m, w.skin_m);
  const auto& start = w.neighbours.start();
  const auto& nb = w.neighbours.neighbour();
  auto& hist = w.neighbours.history();
  for (const SettledContact& c : bed.contacts) {
    ContactHistory h;
    h.tangential_displacement_m = c.tangential_displacement_m;
    h.overlap_m = c.overlap_m;
    h.active = true;
    if (c.b < 0) {
      w.wall_history.at(-1 - c.b).at(c.a) = h;
      continue;
    }
    const auto row_end = nb.begin() + start.at(c.a + 1);
    const auto it = std::lower_bound(nb.begin() + start[c.a], row_end, c.b);
    if (it != row_end && *it == c.b) hist[it - nb.begin()] = h;
  }
}

// The active contacts of a world with their histories (the inverse of the above).
std::vector<SettledContact> active_contacts(const World& w) {
  std::vector<SettledContact> out;
  const auto& start = w.neighbours.start();
  const auto& nb = w.neighbours.neighbour();
  const auto& hist = w.neighbours.history();
  for (int i = 0; i + 1 < static_cast<int>(start.size()) && !hist.empty(); ++i) {
    for (int k = start[i]; k < start[i + 1]; ++k) {
      if (hist[k].active)
        out.push_back({i, nb[k], hist[k].tangential_displacement_m, hist[k].overlap_m});
    }
  }
  for (std::size_t wi = 0; wi < w.wall_history.size(); ++wi) {
    for (int i = 0; i < w.size(); ++i) {
      const ContactHistory& h = w.wall_history[wi][i];
      if (h.active)
        out.push_back({i, -1 - static_cast<int>(wi), h.tangential_displacement_m, h.overlap_m});
    }
  }
  return out;
}

LinkOscillator make_link(const DamperScene& s) {
  LinkOscillator link;
  link.enabled = true;
  link.model = s.link.model;
  link.mass_kg = s.link.mass_kg;
  link.stiffness_N_per_m = s.link.stiffness_N_per_m;
  link.damping_Ns_per_m = s.link.damping_Ns_per_m;
  link.omega_rad_s = s.excitation.angular_frequency_rad_s();
  link.amplitude_m = s.excitation.displacement_amplitude_m();
  link.excited = false;
  return link;
}

// Calls the snapshot callback at the output sampling.
class Snapshots {
 public:
  Snapshots(const RunOptions& o, const World& w, double interval_s, double dt_s)
      : options_(o), w_(w), interval_s_(interval_s), dt_s_(dt_s), next_s_(w.time_s) {}
  void maybe(std::string_view phase) {
    if (!options_.on_snapshot || w_.time_s + 0.5 * dt_s_ < next_s_) return;
    next_s_ += interval_s_;
    Snapshot snap{w_.time_s, phase, &w_.position_m, &w_.velocity_m_s, &w_.radius_m,
                  &w_.contact_count};
    options_.on_snapshot(snap);
  }

 private:
  const RunOptions& options_;
  const World& w_;
  double interval_s_, dt_s_, next_s_;
};

}  // namespace

DamperScene settle_inputs(const DamperScene& s) {
  DamperScene k;
  k.link.length_m = s.link.length_m;
  k.link.inner_diameter_m = s.link.inner_diameter_m;
  k.granules = s.granules;
  k.wall = s.wall;
  k.effects = s.effects;
  k.contact = s.contact;
  k.numerics.time_step_s = s.numerics.time_step_s;
  k.numerics.allow_unstable_time_step = s.numerics.allow_unstable_time_step;
  k.numerics.integrator = s.numerics.integrator;
  k.numerics.seed = s.numerics.seed;
  k.numerics.settle_max_s = s.numerics.settle_max_s;
  k.numerics.settle_kinetic_energy_J = s.numerics.settle_kinetic_energy_J;
  k.numerics.max_overlap_fraction = s.numerics.max_overlap_fraction;
  k.numerics.skin_fraction = s.numerics.skin_fraction;
  k.numerics.expected_max_speed_m_s = s.numerics.expected_max_speed_m_s;
  return k;
}

namespace {

// The granules at rest on their starting sites, before settling.
SettledBed unsettled_bed(const DamperScene& scene) {
  SettledBed bed;
  const std::vector<Sphere> spheres =
      starting_spheres(scene, bed.settle.source, bed.settle.ceiling_z_m);
  for (const Sphere& sp : spheres) {
    bed.position_m.push_back(sp.centre_m);
    bed.radius_m.push_back(sp.radius_m);
  }
  bed.velocity_m_s.assign(spheres.size(), Vec3::Zero());
  bed.angular_velocity_rad_s.assign(spheres.size(), Vec3::Zero());
  bed.settle.threshold_J = scene.numerics.settle_kinetic_energy_J;
  return bed;
}

// How fast a pressed bed's ceiling end cap moves in while it is short of home or far from
// its preload (docs/model.md "A pressed bed"). The press is not quasi-static at any speed
// one can afford: pressing 18,000 granules of 3 mm into the paper's rod, a granule overlap
// passed 1 % of the diameter 4.8 mm into the press at 0.5 m/s and 8.1 mm in at 0.1 m/s (a
// compaction front runs ahead of the cap). 0.1 m/s costs 10 ms of settling a millimetre.
constexpr double kPressSpeed_m_s = 0.1;
// The largest granule overlap a press may make, as a fraction of the diameter: Hertz's
// law, which the contacts follow, assumes a contact radius small against the granule's;
// at this overlap it is 0.14 of the radius.
constexpr double kPressOverlapLimit = 0.01;
// Home, the cap is a servo on its force F against the preload P: it moves in at
// kPressSpeed_m_s kServoGain (P - F) / P, at most kPressSpeed_m_s, backing off where F > P
// (as fast at most, and not beyond home), and is bolted once F (averaged over
// kForceAverage_s) has stayed within kPreloadTolerance of P for kPressStand_s. Under the
// press the bed flows before it holds (the paper's lattice bed gives way 5 mm past home at
// 40 N, about 15 N per mm), so a servo without the gain crawled for a tenth of a second. A
// cap that stopped where F first reached P (at 0.5 m/s) left a compaction front behind it
// 15 times the preload (1,559 N on the cap for 100 N).
constexpr double kServoGain = 10;
constexpr double kPreloadTolerance = 0.05;
constexpr double kPressStand_s = 0.002;
constexpr double kForceAverage_s = 2e-4;

// A pressed bed's ceiling end cap: driven in at kPressSpeed_m_s until it is home at the
// link's length, then to the scene's end_cap_preload_N, then held (bolted) through the rest
// of settling and the excitation. Its position travels in the settle report, so that a
// checkpoint of the settling resumes the press where it was.
class EndCapPress {
 public:
  EndCapPress(const DamperScene& s, World& w, SettleReport& report)
      : s_(s), w_(w), report_(report), preload_N_(s.granules.end_cap_preload_N.value_or(0)) {
    if (s.granules.packing != PackingMethod::pressed || !s.granules.packing_file.empty()) {
      report_.end_cap_held = true;
      return;
    }
    if (report_.end_cap_held) return;
    if (cap().point_m.z() <= length_m() && preload_N_ <= 0) {
      hold();  // the rod's own lattice: home at once, nothing to press
      return;
    }
    // Short of home at full speed; home, the servo's speed from its force (a resumed press
    // goes on from the force its checkpoint kept).
    cap().axial_speed_m_s = cap().point_m.z() > length_m() ? -kPressSpeed_m_s
                                                           : servo_speed_m_s(report_.press_force_N);
  }
  bool pressing() const { return !report_.end_cap_held; }
  void move(double dt_s) {
    if (!pressing()) return;
    const bool was_out = cap().point_m.z() > length_m();
    double z = cap().point_m.z() + cap().axial_speed_m_s * dt_s;
    if (was_out && preload_N_ <= 0) z = std::max(z, length_m());  // home, and no further
    if (!was_out) z = std::min(z, length_m());  // a servo backs off no further than home
    cap().point_m.z() = z;
    report_.ceiling_z_m = z;
  }
  void after_step(const StepTally& t, double dt_s) {
    if (!pressing()) return;
    if (0.5 * t.worst_overlap_ratio > kPressOverlapLimit) refuse(t);
    if (cap().point_m.z() > length_m()) return;
    if (preload_N_ <= 0) {
      hold();
      return;
    }
    // The cap's force from step to step is granules hitting it; the servo follows its
    // average over kForceAverage_s.
    double& force_N = report_.press_force_N;
    force_N += (t.wall_force_N[1].z() - force_N) * std::min(1.0, dt_s / kForceAverage_s);
    const double F = force_N;
    if (F > preload_N_ && cap().point_m.z() >= length_m()) {
      hold();  // home already presses harder than asked: no servo backs off beyond home
      return;
    }
    cap().axial_speed_m_s = servo_speed_m_s(F);
    const bool near = std::abs(preload_N_ - F) <= kPreloadTolerance * preload_N_;
    double& stood_s = report_.press_stood_s;
    stood_s = near ? stood_s + dt_s : 0.0;
    if (stood_s >= kPressStand_s) hold();
  }
  // settle_max_s ran out before the cap was held.
  void refuse_if_pressing() const {
    if (!pressing()) return;
    throw Error(ErrorKind::refused, "/numerics/settle_max_s",
                "ran out while the ceiling end cap was still being pressed in (at z = " +
                    number_text(cap().point_m.z()) + " m, home at " + number_text(length_m()) +
                    " m, moving at " + number_text(kPressSpeed_m_s) + " m/s)",
                "more than " + number_text(s_.numerics.settle_max_s) +
                    " s: the press's travel at " + number_text(kPressSpeed_m_s) +
                    " m/s and the time the bed then takes to settle");
  }
  // The link's bounds while the cap stands beyond its length (check_state).
  LinkSpec bounds_link() const {
    LinkSpec link = s_.link;
    link.length_m = std::max(link.length_m, cap().point_m.z());
    return link;
  }

 private:
  double servo_speed_m_s(double F) const {
    return -kPressSpeed_m_s * std::clamp(kServoGain * (preload_N_ - F) / preload_N_, -1.0, 1.0);
  }
  Wall& cap() { return w_.walls[1]; }
  const Wall& cap() const { return w_.walls[1]; }
  double length_m() const { return s_.link.length_m; }
  void hold() {
    cap().axial_speed_m_s = 0;
    report_.end_cap_held = true;
    report_.ceiling_z_m = cap().point_m.z();
  }
  [[noreturn]] void refuse(const StepTally& t) const {
    const double z = cap().point_m.z(), L = length_m();
    const std::string overlap = "a granule overlap reached " +
                                number_text(100 * 0.5 * t.worst_overlap_ratio) +
                                " % of the diameter (the press's limit is " +
                                number_text(100 * kPressOverlapLimit) +
                                " %: beyond it Hertz's law, which the contacts follow, fails)";
    if (z > L) {
      const GranulesSpec& g = s_.granules;
      const double about = std::floor(w_.size() * L / z);
      const double granule_kg = w_.mass_kg.empty() ? 0 : w_.mass_kg[0];
      throw Error(ErrorKind::refused,
                  g.count ? "/granules/count" : g.mass_kg ? "/granules/mass_kg" : "/granules/fill_ratio",
                  std::to_string(w_.size()) + " granules cannot be pressed into the " +
                      number_text(L) + " m rod: with the ceiling end cap at z = " + number_text(z) +
                      " m, " + number_text(1e3 * (z - L)) + " mm short of home, " + overlap,
                  "at most about " + number_text(about) + " granules (" +
                      number_text(about * granule_kg) +
                      " kg), the count per length of the column where the press stopped");
    }
    throw Error(ErrorKind::refused, "/granules/end_cap_preload_N",
                "asks for " + number_text(preload_N_) + " N, but the bed pushed the ceiling end cap "
                "out with " + number_text(t.wall_force_N[1].z()) + " N, " +
                    number_text(1e6 * (L - z)) + " um past home, when " + overlap,
                "at most about " + number_text(t.wall_force_N[1].z()) + " N for this bed");
  }
  const DamperScene& s_;
  World& w_;
  SettleReport& report_;
  double preload_N_;
};

// The settled bed's measures in the settle report (SettleReport).
void measure_bed(const World& w, const StepTally& t, const DamperScene& s, SettleReport& r) {
  const double R = 0.5 * s.link.inner_diameter_m;
  r.ceiling_z_m = w.walls[1].point_m.z();
  double granules_m3 = 0;
  for (double radius : w.radius_m) granules_m3 += 4.0 / 3.0 * std::numbers::pi * std::pow(radius, 3);
  r.solid_fraction = granules_m3 / (std::numbers::pi * R * R * (r.ceiling_z_m - w.walls[0].point_m.z()));
  // Touching pairs, from the neighbour list (it holds every pair within reach once each).
  long touching = 0;
  const auto& start = w.neighbours.start();
  const auto& nb = w.neighbours.neighbour();
  for (int i = 0; i + 1 < static_cast<int>(start.size()); ++i) {
    for (int k = start[i]; k < start[i + 1]; ++k) {
      const int j = nb[k];
      const double reach = w.radius_m[i] + w.radius_m[j];
      if ((w.position_m[i] - w.position_m[j]).squaredNorm() < reach * reach) ++touching;
    }
  }
  r.coordination_number = w.size() > 0 ? 2.0 * static_cast<double>(touching) / w.size() : 0;
  r.largest_overlap_fraction = 0.5 * t.worst_overlap_ratio;
  r.floor_force_N = -t.wall_force_N[0].z();
  r.ceiling_force_N = t.wall_force_N[1].z();
}

}  // namespace

SettledBed settle_damper(const DamperScene& scene, const RunOptions& options) {
  RunClock clock(options);
  // A checkpoint of this settling replaces the pouring and the steps before it.
  const std::optional<ResumePoint> resumed = resume_point(options, "settle");
  SettledBed bed = resumed ? resumed->bed : unsettled_bed(scene);
  const bool pressed = scene.granules.packing == PackingMethod::pressed &&
                       scene.granules.packing_file.empty();
  const bool settle = scene.granules.packing_file.empty() && !bed.radius_m.empty() &&
                      (scene.effects.gravity || pressed);
  if (!settle) return bed;
  {
    // A step the whole scene cannot run is refused before any work, with the scene's
    // own bound (settling alone sees slower impacts and a looser bound).
    RunStats scene_stats;
    choose_time_step(scene.numerics, time_step_bounds(scene), scene_stats);
  }

  // Settling sees only the settle inputs, so that every scene sharing them settles
  // alike; in particular its step comes from them, not from the excitation.
  const DamperScene s = settle_inputs(scene);
  RunStats stats;
  const TimeStepBounds bounds = time_step_bounds(s);
  const double dt = choose_time_step(s.numerics, bounds, stats);
  World w;
  build_damper_world(s, bed, options, w);
  LinkOscillator link = make_link(s);
  Stepper stepper(w, link, s.numerics.integrator, dt);
  const LoopState state{w, link, stepper};
  long k = 0;
  if (resumed) {
    restore(*resumed, state);
    k = resumed->next_k;
    bed.resumed_at_step = w.step;
  } else {
    stepper.initialise();
  }
  CheckpointWriter checkpoints(options, "settle", bed, resumed ? resumed->wall_time_before_s : 0);
  Snapshots snapshots(options, w, scene.output.sample_interval_s, dt);

  // Link held still, gravity on, until the mean kinetic energy per granule falls below
  // the threshold (checked every 100 steps, after the first 5 ms: the bed starts at
  // rest; a pressed bed's 5 ms count from when its cap is held) or settle_max_s passes.
  bed.settle.performed = true;
  const long max_steps = std::lround(s.numerics.settle_max_s / dt);
  const long min_steps = std::min(max_steps, std::lround(0.005 / dt));
  EndCapPress press(s, w, bed.settle);
  for (; k < max_steps; ++k) {
    if (press.pressing()) bed.settle.end_cap_held_at_step = k + 1;
    press.move(dt);
    stepper.step();
    press.after_step(stepper.tally(), dt);
    snapshots.maybe("settle");
    if (k % kCheckEvery == 0) check_state(w, press.bounds_link(), bounds);
    if (k % 100 == 0 && k >= bed.settle.end_cap_held_at_step + min_steps &&
        w.kinetic_energy_J() / w.size() < s.numerics.settle_kinetic_energy_J) {
      bed.settle.criterion_met = true;
      break;
    }
    const double done = static_cast<double>(k) / static_cast<double>(max_steps);
    checkpoints.around_tick(k, clock, state, [&] { clock.tick(k, "settle", done, w.time_s, done); });
  }
  press.refuse_if_pressing();
  check_state(w, press.bounds_link(), bounds);
  measure_bed(w, stepper.tally(), s, bed.settle);
  bed.settle.steps = k;
  bed.settle.settle_time_s = w.time_s;
  bed.settle.kinetic_energy_per_granule_J = w.kinetic_energy_J() / w.size();
  bed.position_m = w.position_m;
  bed.velocity_m_s = w.velocity_m_s;
  bed.angular_velocity_rad_s = w.angular_velocity_rad_s;
  bed.contacts = active_contacts(w);
  bed.end_time_s = w.time_s;
  bed.steps = w.step;
  bed.wall_time_s = clock.elapsed_s() + (resumed ? resumed->wall_time_before_s : 0);
  return bed;
}

ExcitationSampling excitation_sampling(const DamperScene& s, double dt) {
  const double period_s = 2 * std::numbers::pi / s.excitation.angular_frequency_rad_s();
  ExcitationSampling sampling;
  sampling.excite_steps = std::max(1L, std::lround(s.numerics.duration_s / dt));
  sampling.stride = std::max(1, static_cast<int>(std::lround(period_s / kSamplesPerPeriod / dt)));
  sampling.samples = static_cast<std::size_t>(sampling.excite_steps / sampling.stride);
  sampling.per_window = static_cast<std::size_t>(
      std::lround(s.numerics.steady_state_cycles * period_s / (sampling.stride * dt)));
  if (sampling.per_window < 8 || sampling.samples < sampling.per_window) {
    throw Error(ErrorKind::refused, "/numerics/duration_s",
                "the excitation lasts " + number_text(s.numerics.duration_s) +
                    " s, shorter than the measurement window of " +
                    std::to_string(s.numerics.steady_state_cycles) + " cycles, " +
                    number_text(s.numerics.steady_state_cycles * period_s) + " s",
                "a duration of at least that, ideally several windows");
  }
  if (const auto& stop = s.numerics.stop) {
    sampling.per_stop_window = static_cast<std::size_t>(
        std::lround(stop->window_cycles * period_s / (sampling.stride * dt)));
    // The same floor as the measurement window: fewer samples than 8 do not fit a
    // sinusoid with its offset reliably.
    if (sampling.per_stop_window < 8) {
      throw Error(ErrorKind::refused, "/numerics/stop/window_cycles",
                  "a window of " + std::to_string(stop->window_cycles) + " cycle(s) holds only " +
                      std::to_string(sampling.per_stop_window) +
                      " samples of the link at this time step",
                  "more cycles per window (at least 8 samples), or a smaller time step");
    }
  }
  return sampling;
}

DamperResult run_damper(const DamperScene& s, const RunOptions& given_options) {
  // No granules: no settling to do (and the closed form answers, below). Counted without
  // pouring a bed: the settle phase pours it.
  if (s.granules.packing_file.empty() && requested_granule_count(s) == 0) {
    return run_damper_from(s, SettledBed{}, given_options);
  }
  const CheckedResume checked(given_options);
  const RunOptions& options = checked.options();
  // A checkpoint of the excitation carries its bed's record: the settling is done.
  const std::optional<ResumePoint> exciting = resume_point(options, "excite");
  const SettledBed bed = exciting ? exciting->bed : settle_damper(s, options);
  DamperResult r = run_damper_from(s, bed, options);
  if (r.stats.resumed_at_step == 0) r.stats.resumed_at_step = bed.resumed_at_step;
  // One run: its figures cover both phases.
  r.stats.steps += bed.steps;
  r.stats.wall_time_s += bed.wall_time_s;
  r.stats.particle_steps_per_s = r.stats.wall_time_s > 0
                                     ? static_cast<double>(r.granule_count) *
                                           static_cast<double>(r.stats.steps) / r.stats.wall_time_s
                                     : 0;
  return r;
}

DamperResult run_damper_from(const DamperScene& s, const SettledBed& bed,
                             const RunOptions& options, SettledBed* left) {
  RunClock clock(options);
  DamperResult r;
  r.model = model_name(s.link.model);
  r.frequency_Hz = s.excitation.frequency_Hz;
  r.excitation_amplitude_m = s.excitation.displacement_amplitude_m();
  r.bare_transmissibility_dB = bare_transmissibility_dB(s.link, s.excitation.frequency_Hz);
  r.stats.effects = s.effects;
  r.settle = bed.settle;
  const double omega = s.excitation.angular_frequency_rad_s();
  const Material& g = s.granules.material;
  r.granule_count = static_cast<int>(bed.radius_m.size());
  for (double radius : bed.radius_m) {
    r.granule_mass_kg += g.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * std::pow(radius, 3);
  }

  // No granules: the closed form is the answer (no DEM), unless a test forces the DEM path.
  if (bed.radius_m.empty() && !options.force_dem_without_granules) {
    r.closed_form = true;
    r.transmissibility_dB = r.bare_transmissibility_dB;
    r.damping_effect_dB = 0;
    r.link_amplitude_m = r.excitation_amplitude_m * std::pow(10.0, r.transmissibility_dB / 20);
    r.steady_state_reached = true;
    r.steady_state_time_s = 0.0;
    r.stop = {"closed-form", 0.0};
    Uncertainty exact;  // the closed form has no step, duration or bed to be off by
    exact.drift_dB = 0;
    exact.setting_dB = 0;
    exact.setting = "the closed form (no granules, no DEM)";
    exact.seed_scatter_source = "none: no granules";
    r.uncertainty = exact;
    r.stats.effects = Effects{false, false, false, false};
    add_rigid_mass_split(s.link, r);
    return r;
  }

  const TimeStepBounds bounds = time_step_bounds(s);
  const double dt = choose_time_step(s.numerics, bounds, r.stats);
  World w;
  build_damper_world(s, bed, options, w);
  LinkOscillator link = make_link(s);
  Stepper stepper(w, link, s.numerics.integrator, dt);
  // A checkpoint of this excitation: the state restored over the world built from the bed.
  const std::optional<ResumePoint> resumed = resume_point(options, "excite");
  const ExcitationSampling sampling = excitation_sampling(s, dt);
  const long excite_steps = sampling.excite_steps;
  Snapshots snapshots(options, w, s.output.sample_interval_s, dt);
  const long settle_done = bed.steps;

  Samples samples;
  std::optional<SteadyStop> steady_stop;
  if (s.numerics.stop) steady_stop.emplace(*s.numerics.stop, s.numerics.duration_s);
  r.stop = {"duration", s.numerics.duration_s};
  const LoopState state{w, link, stepper, &samples, &r.series, &steady_stop};
  long first_k = 1;
  if (resumed) {
    restore(*resumed, state);
    first_k = resumed->next_k;
    r.stats.resumed_at_step = w.step;
  } else {
    // Excite, from the link at rest in its equilibrium (prescribed: on its path).
    link.excited = true;
    link.time_origin_s = w.time_s;
    if (link.model == LinkModel::prescribed) {
      link.z_m = 0;
      link.v_m_s = link.z2_velocity(w.time_s);
    }
    stepper.initialise();
  }
  const double t0 = link.time_origin_s;
  const double wall_time_before_s = resumed ? resumed->wall_time_before_s : 0;
  CheckpointWriter checkpoints(options, "excite", bed, wall_time_before_s);
  const int stride = sampling.stride;
  const long series_stride = std::max(1L, std::lround(s.output.sample_interval_s / dt));
  for (long k = first_k; k <= excite_steps; ++k) {
    stepper.step();
    const StepTally& tally = stepper.tally();
    samples.acc_floor += tally.wall_force_N[0].z();
    samples.acc_ceiling += tally.wall_force_N[1].z();
    samples.acc_wall += tally.wall_force_N[2].z();
    samples.acc_z2 += link.z2(w.time_s);
    ++samples.acc_n;
    const double t = w.time_s - t0;
    if (k % stride == 0) {
      samples.t.push_back(t);
      samples.z1.push_back(link.z_m);
      samples.z2.push_back(samples.acc_z2 / samples.acc_n);
      samples.floor.push_back(samples.acc_floor / samples.acc_n);
      samples.ceiling.push_back(samples.acc_ceiling / samples.acc_n);
      samples.wall.push_back(samples.acc_wall / samples.acc_n);
      samples.acc_floor = samples.acc_ceiling = samples.acc_wall = samples.acc_z2 = 0;
      samples.acc_n = 0;
      if (steady_stop && samples.t.size() % sampling.per_stop_window == 0 &&
          samples.t.size() >= sampling.per_window &&
          steady_stop->add_window(t, stop_window_level_dB(samples, sampling.per_stop_window,
                                                          omega, link.model))) {
        r.stop = {"steady", t};
        break;
      }
    }
    if (k % series_stride == 0) {
      r.series.push_back({t, link.z_m, link.z2(w.time_s), tally.wall_force_N[0].z(),
                          tally.wall_force_N[1].z(), tally.wall_force_N[2].z()});
    }
    snapshots.maybe("excite");
    if (k % kCheckEvery == 0) check_state(w, s.link, bounds);
    checkpoints.around_tick(k, clock, state, [&] {
      clock.tick(k, "excite", static_cast<double>(k) / static_cast<double>(excite_steps), w.time_s,
                 static_cast<double>(settle_done + k) /
                     static_cast<double>(settle_done + excite_steps));
    });
  }
  check_state(w, s.link, bounds);
  if (!std::isfinite(link.z_m)) throw Error(ErrorKind::failed, "", "the link displacement is not finite");

  // Measure over the last whole cycles (docs/model.md "What is measured").
  const std::size_t per_window = sampling.per_window;
  const std::size_t n = samples.t.size();
  const std::size_t begin = n - per_window;
  const std::vector<double> tw(samples.t.begin() + begin, samples.t.end());
  auto window = [&](const std::vector<double>& y) {
    return std::vector<double>(y.begin() + begin, y.end());
  };
  const std::complex<double> Z1 = fit_sinusoid(tw, window(samples.z1), omega);
  r.link_amplitude_m = std::abs(Z1);
  r.measurement_window_s = tw.back() - tw.front();
  const std::complex<double> F_floor = fit_sinusoid(tw, window(samples.floor), omega);
  const std::complex<double> F_ceiling = fit_sinusoid(tw, window(samples.ceiling), omega);
  const std::complex<double> F_wall = fit_sinusoid(tw, window(samples.wall), omega);
  r.contact_force_amplitude_N = {std::abs(F_floor), std::abs(F_ceiling), std::abs(F_wall),
                                 std::abs(F_floor + F_ceiling + F_wall)};
  if (link.model == LinkModel::prescribed) {
    // Shaker rig: apparent mass = drive force / link acceleration at the drive frequency.
    // The drive force is what holds the bed on the prescribed motion: minus the force
    // the granules exert on the link. Power = (1/2) Re(F conj(V)).
    const std::complex<double> Z2 = fit_sinusoid(tw, window(samples.z2), omega);
    const std::complex<double> accel = -omega * omega * Z2;
    const std::complex<double> drive = -(F_floor + F_ceiling + F_wall);
    const std::complex<double> M = drive / accel;
    if (begin >= per_window) {
      // The same fit over the window before: M = F / (w^2 Z2), F the granules' total force.
      const auto before = [&](const std::vector<double>& y) {
        return std::vector<double>(y.begin() + (begin - per_window), y.begin() + begin);
      };
      const std::vector<double> tb = before(samples.t);
      std::vector<double> total = before(samples.floor);
      const std::vector<double> ceiling = before(samples.ceiling), wall = before(samples.wall);
      for (std::size_t i = 0; i < total.size(); ++i) total[i] += ceiling[i] + wall[i];
      const std::complex<double> M_before =
          fit_sinusoid(tb, total, omega) / (omega * omega * fit_sinusoid(tb, before(samples.z2), omega));
      r.apparent_mass_spread_kg = std::abs(M - M_before);
    }
    r.apparent_mass_kg = std::abs(M);
    r.apparent_mass_phase_deg = std::arg(M) * 180 / std::numbers::pi;
    const std::complex<double> velocity = std::complex<double>(0, omega) * Z2;
    r.dissipated_power_W = 0.5 * std::real(drive * std::conj(velocity));
    r.transmissibility_dB = 0;
  } else {
    r.transmissibility_dB = 20 * std::log10(r.link_amplitude_m / r.excitation_amplitude_m);
  }
  r.damping_effect_dB = r.bare_transmissibility_dB - r.transmissibility_dB;

  // Steady state: consecutive windows whose amplitudes agree to the tolerance, from
  // some window on to the end.
  // Windows are aligned to the end: the last window is the measurement window.
  std::vector<double> amplitudes, window_end_s;
  for (std::size_t e = n; e >= per_window; e -= per_window) {
    amplitudes.insert(amplitudes.begin(), window_amplitude(samples, e - per_window, e, omega));
    window_end_s.insert(window_end_s.begin(), samples.t[e - 1]);
    if (e < 2 * per_window) break;
  }
  r.steady_state_reached = false;
  for (std::size_t k = amplitudes.size(); k-- > 1;) {
    const double change = std::abs(amplitudes[k] - amplitudes[k - 1]) / amplitudes[k];
    if (change >= s.numerics.steady_state_tolerance) break;
    r.steady_state_reached = true;
    r.steady_state_time_s = window_end_s[k - 1];
  }
  if (link.model != LinkModel::prescribed) {
    UncertaintyInputs inputs{dt, bounds.auto_time_step_s, r.stop.time_s, {}, 0, false,
                             static_cast<double>(r.granule_count)};
    const double sample_s = static_cast<double>(sampling.stride) * dt;
    if (amplitudes.size() >= 2) {
      for (double a : amplitudes) inputs.window_levels_dB.push_back(20 * std::log10(a));
      inputs.window_s = static_cast<double>(per_window) * sample_s;
    } else if (n >= 16) {
      // Two windows do not fit: the excitation's two halves (at least 8 samples each, the
      // floor of a fit) stand in for them.
      const std::size_t half = n / 2;
      for (std::size_t e : {n - half, n})
        inputs.window_levels_dB.push_back(20 * std::log10(window_amplitude(samples, e - half, e, omega)));
      inputs.window_s = static_cast<double>(half) * sample_s;
      inputs.windows_are_halves = true;
    }
    r.uncertainty = estimate_uncertainty(s, inputs);
  }
  add_uncertainty_warnings(s, r, r.stats.warnings);

  r.energy = stepper.energy().finish(w, stepper.synchronised());
  r.stats.time_step_s = dt;
  r.stats.steps = w.step - settle_done;
  r.stats.simulated_time_s = w.time_s;
  r.stats.wall_time_s = clock.elapsed_s() + wall_time_before_s;
  r.stats.particle_steps_per_s = r.stats.wall_time_s > 0 ? static_cast<double>(w.size()) *
                                                               static_cast<double>(r.stats.steps) /
                                                               r.stats.wall_time_s
                                                         : 0;
  r.stats.threads = w.threads;
  r.stats.neighbour_rebuilds = w.neighbours.builds();
  for (double v : {r.transmissibility_dB, r.link_amplitude_m, r.energy.relative_balance_error}) {
    if (!std::isfinite(v)) throw Error(ErrorKind::failed, "", "the result is not finite (a numerical failure)");
  }
  add_rigid_mass_split(s.link, r);
  if (left != nullptr) {
    // The bed as the link carries it: shifted into the link's frame, its axial velocity
    // less the link's, so that the next run starts it with the link at rest at z = 0, as
    // it starts a settled bed. Contact geometry and histories are unchanged by the shift.
    SettledBed out;
    out.position_m = w.position_m;
    out.velocity_m_s = w.velocity_m_s;
    for (Vec3& x : out.position_m) x.z() -= link.z_m;
    for (Vec3& v : out.velocity_m_s) v.z() -= link.v_m_s;
    out.angular_velocity_rad_s = w.angular_velocity_rad_s;
    out.radius_m = w.radius_m;
    out.contacts = active_contacts(w);
    out.settle = bed.settle;
    out.end_time_s = w.time_s;
    out.steps = w.step;
    *left = std::move(out);
  }
  return r;
}

}  // namespace granudamp
