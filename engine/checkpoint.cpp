// Checkpoints of a damper run (engine/checkpoint.hpp, engine/checkpoint_state.hpp).
//
// Layout (ByteWriter records, little-endian):
//   "granudamp-checkpoint 2\n"   format
//   text engine version, text identity, text phase, i64 step
//   u64 payload bytes, payload
//   u64 checksum: FNV-1a (64 bit) of every byte before it
// The payload: the bed header (settle report, settle steps, end and wall time), the loop
// counter and the phase's wall time, then the world (write_world) and, when exciting,
// the samples, the series and the stop rule's windows.
#include <cstdint>

#include "byte_codec.hpp"
#include "checkpoint_state.hpp"
#include "error.hpp"

namespace granudamp {
namespace {

// Bump when the payload changes shape: a checkpoint of another format is then refused
// (and the job run from its start) rather than misread.
// Version 2 adds the settle report's bed measures (write_bed_measures) after it.
constexpr std::string_view kMagic = "granudamp-checkpoint 2\n";
constexpr std::string_view kWhat = "the checkpoint";

// FNV-1a over the bytes. Why not SHA-256 (results/digest.hpp): the engine links no store
// code, and a checkpoint needs to catch damage, not an adversary. Each step of FNV-1a
// (xor a byte, multiply by an odd number mod 2^64) is a bijection of the running state, so
// any one changed byte always changes the sum; a truncated checkpoint passes only if its
// last eight bytes happen to equal the sum of the rest (a chance of 2^-64).
std::uint64_t fnv1a64(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

void write_history(ByteWriter& out, const ContactHistory& h) {
  out.vector(h.tangential_displacement_m);
  out.f64(h.overlap_m);
  out.i64(h.event);
  out.flag(h.active);
}
ContactHistory read_history(ByteReader& in) {
  ContactHistory h;
  h.tangential_displacement_m = in.vector();
  h.overlap_m = in.f64();
  h.event = static_cast<int>(in.i64());
  h.active = in.flag();
  return h;
}
constexpr std::size_t kHistoryBytes = 48;

void write_histories(ByteWriter& out, const std::vector<ContactHistory>& hs) {
  out.u64(hs.size());
  for (const ContactHistory& h : hs) write_history(out, h);
}
std::vector<ContactHistory> read_histories(ByteReader& in) {
  const std::uint64_t n = in.u64();
  if (n > in.left() / kHistoryBytes) in.fail("is truncated");
  std::vector<ContactHistory> hs(n);
  for (ContactHistory& h : hs) h = read_history(in);
  return hs;
}

void write_tally(ByteWriter& out, const StepTally& t) {
  for (double v : {t.dissipated_normal_J, t.dissipated_rolling_J, t.friction_work_J,
                   t.friction_spring_change_J, t.link_work_J, t.worst_overlap_ratio,
                   t.worst_speed_m_s}) {
    out.f64(v);
  }
  out.i64(t.worst_particle);
  out.i64(t.worst_partner);
  out.counted(t.wall_force_N);
}
StepTally read_tally(ByteReader& in) {
  StepTally t;
  for (double* v : {&t.dissipated_normal_J, &t.dissipated_rolling_J, &t.friction_work_J,
                    &t.friction_spring_change_J, &t.link_work_J, &t.worst_overlap_ratio,
                    &t.worst_speed_m_s}) {
    *v = in.f64();
  }
  t.worst_particle = static_cast<int>(in.i64());
  t.worst_partner = static_cast<int>(in.i64());
  t.wall_force_N = in.counted_vectors();
  return t;
}

// The link's state; its constants come from the scene.
void write_link(ByteWriter& out, const LinkOscillator& l) {
  out.flag(l.excited);
  for (double v : {l.time_origin_s, l.z_m, l.v_m_s, l.a_m_s2, l.v_eval_m_s, l.granule_force_N})
    out.f64(v);
}
void read_link(ByteReader& in, LinkOscillator& l) {
  l.excited = in.flag();
  for (double* v : {&l.time_origin_s, &l.z_m, &l.v_m_s, &l.a_m_s2, &l.v_eval_m_s,
                    &l.granule_force_N}) {
    *v = in.f64();
  }
}

void write_energy(ByteWriter& out, const EnergyAccumulator& e) {
  for (double v : {e.link_work_J, e.normal_J, e.friction_J, e.rolling_J, e.kinetic0_J,
                   e.elastic0_J, e.potential0_J}) {
    out.f64(v);
  }
}
void read_energy(ByteReader& in, EnergyAccumulator& e) {
  for (double* v : {&e.link_work_J, &e.normal_J, &e.friction_J, &e.rolling_J, &e.kinetic0_J,
                    &e.elastic0_J, &e.potential0_J}) {
    *v = in.f64();
  }
}

// The granules' per-particle arrays in a fixed order; radii first, so that a reader can
// check them against the world before it takes anything else.
std::vector<Vec3>* particle_arrays(World& w, int which) {
  std::vector<Vec3>* arrays[] = {&w.position_m,       &w.velocity_m_s,      &w.angular_velocity_rad_s,
                                 &w.force_N,          &w.torque_Nm,         &w.eval_velocity_m_s,
                                 &w.eval_angular_velocity_rad_s};
  return which < 7 ? arrays[which] : nullptr;
}

void write_world(ByteWriter& out, const LoopState& s) {
  World& w = s.world;
  out.counted(w.radius_m);
  for (int a = 0; std::vector<Vec3>* v = particle_arrays(w, a); ++a) out.counted(*v);
  out.f64(w.time_s);
  out.i64(w.step);
  out.f64(w.link_z_m);
  out.f64(w.link_v_m_s);
  out.u64(w.wall_history.size());
  for (const auto& hs : w.wall_history) write_histories(out, hs);
  const NeighbourList::State nl = w.neighbours.state();
  out.flag(nl.valid);
  out.i64(nl.builds);
  out.counted(nl.reference_position_m);
  out.counted(nl.start);
  out.counted(nl.neighbour);
  write_histories(out, nl.history);
  write_link(out, s.link);
  write_tally(out, s.stepper.tally());
  write_energy(out, s.stepper.energy());
}

void read_world(ByteReader& in, const LoopState& s) {
  World& w = s.world;
  if (in.counted_doubles() != w.radius_m) in.fail("holds other granules than its scene");
  for (int a = 0; std::vector<Vec3>* v = particle_arrays(w, a); ++a) {
    std::vector<Vec3> values = in.counted_vectors();
    if (values.size() != v->size()) in.fail("holds other granules than its scene");
    *v = std::move(values);
  }
  w.time_s = in.f64();
  w.step = in.i64();
  w.link_z_m = in.f64();
  w.link_v_m_s = in.f64();
  if (in.u64() != w.wall_history.size()) in.fail("holds other walls than its scene");
  for (auto& hs : w.wall_history) {
    std::vector<ContactHistory> read = read_histories(in);
    if (read.size() != hs.size()) in.fail("holds other walls than its scene");
    hs = std::move(read);
  }
  NeighbourList::State nl;
  nl.valid = in.flag();
  nl.builds = in.i64();
  nl.reference_position_m = in.counted_vectors();
  nl.start = in.counted_ints();
  nl.neighbour = in.counted_ints();
  nl.history = read_histories(in);
  const std::size_t n = w.radius_m.size();
  const bool rows_fit = nl.start.empty() ||
                        (nl.start.size() == n + 1 && nl.start.front() == 0 &&
                         static_cast<std::size_t>(nl.start.back()) == nl.neighbour.size());
  if (!rows_fit || (!nl.history.empty() && nl.history.size() != nl.neighbour.size()) ||
      (nl.valid && nl.reference_position_m.size() != n)) {
    in.fail("has a neighbour list that does not fit its granules");
  }
  for (int j : nl.neighbour) {
    if (j < 0 || static_cast<std::size_t>(j) >= n) in.fail("names a granule it does not hold");
  }
  w.neighbours.restore(std::move(nl));
  read_link(in, s.link);
  s.stepper.resume(read_tally(in));
  read_energy(in, s.stepper.energy());
}

void write_steady_stop(ByteWriter& out, const std::optional<SteadyStop>& rule) {
  out.flag(rule.has_value());
  if (!rule) return;
  const SteadyStop::State s = rule->state();
  out.counted(s.t_s);
  out.counted(s.level_dB);
  out.f64(s.projected_change_dB);
}
void read_steady_stop(ByteReader& in, std::optional<SteadyStop>& rule) {
  if (in.flag() != rule.has_value()) in.fail("does not fit its scene's stop rule");
  if (!rule) return;
  SteadyStop::State s;
  s.t_s = in.counted_doubles();
  s.level_dB = in.counted_doubles();
  s.projected_change_dB = in.f64();
  if (s.t_s.size() != s.level_dB.size()) in.fail("has a stop rule that does not fit");
  rule->restore(std::move(s));
}

void write_samples(ByteWriter& out, const Samples& s, const std::vector<SeriesSample>& series) {
  for (const std::vector<double>* v : {&s.t, &s.z1, &s.z2, &s.floor, &s.ceiling, &s.wall})
    out.counted(*v);
  for (double v : {s.acc_floor, s.acc_ceiling, s.acc_wall, s.acc_z2}) out.f64(v);
  out.i64(s.acc_n);
  out.u64(series.size());
  for (const SeriesSample& x : series) {
    for (double v : {x.t_s, x.z1_m, x.z2_m, x.floor_force_N, x.ceiling_force_N, x.wall_force_N})
      out.f64(v);
  }
}
void read_samples(ByteReader& in, Samples& s, std::vector<SeriesSample>& series) {
  for (std::vector<double>* v : {&s.t, &s.z1, &s.z2, &s.floor, &s.ceiling, &s.wall})
    *v = in.counted_doubles();
  for (double* v : {&s.acc_floor, &s.acc_ceiling, &s.acc_wall, &s.acc_z2}) *v = in.f64();
  s.acc_n = static_cast<int>(in.i64());
  const std::uint64_t n = in.u64();
  if (n > in.left() / 48) in.fail("is truncated");
  series.resize(n);
  for (SeriesSample& x : series) {
    for (double* v : {&x.t_s, &x.z1_m, &x.z2_m, &x.floor_force_N, &x.ceiling_force_N,
                      &x.wall_force_N}) {
      *v = in.f64();
    }
  }
}


// A checkpoint's header and payload after its checks.
struct Opened {
  CheckpointInfo info;
  std::string payload;
};

Opened open_checkpoint(std::string_view blob, std::string_view identity) {
  if (!blob.starts_with(kMagic)) {
    throw Error(ErrorKind::failed, "", "the checkpoint is of another format (expected " +
                        std::string(kMagic.substr(0, kMagic.size() - 1)) + ")");
  }
  // The checksum first: nothing of a damaged checkpoint is read, not even its header.
  if (blob.size() < kMagic.size() + 8) throw Error(ErrorKind::failed, "", "the checkpoint is truncated");
  const std::string_view body = blob.substr(0, blob.size() - 8);
  if (ByteReader(blob.substr(body.size()), std::string(kWhat)).u64() != fnv1a64(body)) {
    throw Error(ErrorKind::failed, "", "the checkpoint fails its checksum: it is truncated or a byte of it changed");
  }
  ByteReader in(body.substr(kMagic.size()), std::string(kWhat));
  Opened o;
  const std::string version = in.text();
  const std::string owner = in.text();
  o.info.phase = in.text();
  o.info.step = in.i64();
  const std::uint64_t payload_bytes = in.u64();
  if (payload_bytes != in.left()) in.fail("is truncated");
  if (version != kEngineVersion) {
    throw Error(ErrorKind::failed, "", "the checkpoint was written by " + version + ", not by this " +
                        std::string(kEngineVersion));
  }
  if (owner != identity) throw Error(ErrorKind::failed, "", "the checkpoint belongs to another job");
  if (o.info.phase != "settle" && o.info.phase != "excite") in.fail("names no phase of a run");
  o.payload = std::string(body.substr(body.size() - payload_bytes));
  return o;
}

}  // namespace

CheckpointInfo read_checkpoint_info(std::string_view blob, std::string_view identity) {
  return open_checkpoint(blob, identity).info;
}

std::optional<ResumePoint> resume_point(const RunOptions& options, std::string_view phase) {
  const CheckpointOptions* c = options.checkpoint;
  if (c == nullptr || c->resume.empty()) return std::nullopt;
  try {
    Opened o = open_checkpoint(c->resume, c->identity);
    if (o.info.phase != phase) return std::nullopt;
    ByteReader in(o.payload, std::string(kWhat));
    ResumePoint point;
    point.bed.settle = read_settle_report(in);
    read_bed_measures(in, point.bed.settle);
    point.bed.end_time_s = in.f64();
    point.bed.steps = in.i64();
    point.bed.wall_time_s = in.f64();
    point.next_k = in.i64();
    point.wall_time_before_s = in.f64();
    point.state = o.payload.substr(o.payload.size() - in.left());
    // The granules as build_damper_world wants them; restore() checks the rest.
    ByteReader granules(point.state, std::string(kWhat));
    point.bed.radius_m = granules.counted_doubles();
    point.bed.position_m = granules.counted_vectors();
    point.bed.velocity_m_s = granules.counted_vectors();
    point.bed.angular_velocity_rad_s = granules.counted_vectors();
    const std::size_t n = point.bed.radius_m.size();
    if (point.bed.position_m.size() != n || point.bed.velocity_m_s.size() != n ||
        point.bed.angular_velocity_rad_s.size() != n || n == 0) {
      granules.fail("holds other granules than its scene");
    }
    return point;
  } catch (const Error& e) {
    if (c->on_dropped) c->on_dropped(e.what());
    return std::nullopt;
  }
}

CheckedResume::CheckedResume(const RunOptions& options) : options_(options) {
  if (options.checkpoint == nullptr || options.checkpoint->resume.empty()) return;
  try {
    read_checkpoint_info(options.checkpoint->resume, options.checkpoint->identity);
  } catch (const Error& e) {
    if (options.checkpoint->on_dropped) options.checkpoint->on_dropped(e.what());
    checkpoint_ = *options.checkpoint;
    checkpoint_.resume.clear();
    options_.checkpoint = &checkpoint_;
  }
}

void restore(const ResumePoint& point, const LoopState& state) {
  ByteReader in(point.state, std::string(kWhat));
  read_world(in, state);
  if (state.samples != nullptr) {
    read_samples(in, *state.samples, *state.series);
    read_steady_stop(in, *state.steady_stop);
  }
  if (!in.done()) in.fail("has trailing bytes");
}

CheckpointWriter::CheckpointWriter(const RunOptions& options, std::string_view phase,
                                   const SettledBed& bed, double wall_time_before_s)
    : options_(options), phase_(phase), bed_(bed), wall_time_before_s_(wall_time_before_s) {}

void CheckpointWriter::poll(long k, double elapsed_s, const LoopState& state, bool cancelling) {
  const CheckpointOptions& c = *options_.checkpoint;
  if (!c.due || !c.write || !c.due(cancelling)) return;
  ByteWriter payload;
  write_settle_report(payload, bed_.settle);
  write_bed_measures(payload, bed_.settle);
  payload.f64(bed_.end_time_s);
  payload.i64(bed_.steps);
  payload.f64(bed_.wall_time_s);
  payload.i64(k + 1);
  payload.f64(wall_time_before_s_ + elapsed_s);
  write_world(payload, state);
  if (state.samples != nullptr) {
    write_samples(payload, *state.samples, *state.series);
    write_steady_stop(payload, *state.steady_stop);
  }

  CheckpointInfo info{phase_, state.world.step};
  ByteWriter out;
  out.out = kMagic;
  out.text(kEngineVersion);
  out.text(c.identity);
  out.text(info.phase);
  out.i64(info.step);
  out.u64(payload.out.size());
  out.out += payload.out;
  out.u64(fnv1a64(out.out));
  c.write(out.out, info);
}

}  // namespace granudamp
