#pragma once
// Little-endian binary records, every double bit for bit: the settled beds a sweep shares
// (sweeper/sweeps/settled_beds.hpp) and the checkpoints of a run (engine/checkpoint.hpp) are
// written with these, so that what is read back runs exactly as what was written. A
// reader that runs out of bytes throws Error saying that `what` is truncated.
#include <bit>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "engine/error.hpp"
#include "engine/result.hpp"
#include "engine/scene.hpp"

namespace granudamp {

class ByteWriter {
 public:
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
  }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void i64(long v) { u64(static_cast<std::uint64_t>(v)); }
  void flag(bool v) { u64(v ? 1 : 0); }
  void text(std::string_view s) {
    u64(s.size());
    out += s;
  }
  void vector(const Vec3& v) {
    f64(v.x());
    f64(v.y());
    f64(v.z());
  }
  void vectors(const std::vector<Vec3>& vs) {
    for (const Vec3& v : vs) vector(v);
  }
  // A count, then the values.
  void counted(const std::vector<Vec3>& vs) {
    u64(vs.size());
    vectors(vs);
  }
  void counted(const std::vector<double>& vs) {
    u64(vs.size());
    for (double v : vs) f64(v);
  }
  void counted(const std::vector<int>& vs) {
    u64(vs.size());
    for (int v : vs) i64(v);
  }
  std::string out;
};

class ByteReader {
 public:
  ByteReader(std::string_view in, std::string what) : in_(in), what_(std::move(what)) {}
  std::uint64_t u64() {
    need(8);
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) {
      v |= std::uint64_t{static_cast<unsigned char>(in_[at_ + static_cast<std::size_t>(i)])}
           << (8 * i);
    }
    at_ += 8;
    return v;
  }
  double f64() { return std::bit_cast<double>(u64()); }
  long i64() { return static_cast<long>(u64()); }
  bool flag() { return u64() != 0; }
  std::string text() {
    const std::uint64_t n = u64();
    need(n);
    std::string s(in_.substr(at_, n));
    at_ += n;
    return s;
  }
  Vec3 vector() {
    const double x = f64(), y = f64(), z = f64();
    return Vec3(x, y, z);
  }
  std::vector<Vec3> vectors(std::size_t n) {
    need(n * 24);
    std::vector<Vec3> vs(n);
    for (Vec3& v : vs) v = vector();
    return vs;
  }
  // The inverses of ByteWriter::counted; a count the bytes left cannot hold is truncation.
  std::vector<Vec3> counted_vectors() { return vectors(count(24)); }
  std::vector<double> counted_doubles() {
    std::vector<double> vs(count(8));
    for (double& v : vs) v = f64();
    return vs;
  }
  std::vector<int> counted_ints() {
    std::vector<int> vs(count(8));
    for (int& v : vs) v = static_cast<int>(i64());
    return vs;
  }
  bool done() const { return at_ == in_.size(); }
  std::size_t left() const { return in_.size() - at_; }
  [[noreturn]] void fail(const std::string& problem) const { throw Error(ErrorKind::failed, "", what_ + " " + problem); }

 private:
  std::size_t count(std::size_t bytes_each) {
    const std::uint64_t n = u64();
    if (n > left() / bytes_each) fail("is truncated");
    return static_cast<std::size_t>(n);
  }
  void need(std::uint64_t n) const {
    if (n > in_.size() - at_) fail("is truncated");
  }
  std::string_view in_;
  std::size_t at_ = 0;
  std::string what_;
};

// A settle report, in the one field order the settled beds and the checkpoints share.
inline void write_settle_report(ByteWriter& out, const SettleReport& s) {
  out.flag(s.performed);
  out.f64(s.settle_time_s);
  out.flag(s.criterion_met);
  out.f64(s.kinetic_energy_per_granule_J);
  out.f64(s.threshold_J);
  out.i64(s.steps);
  out.text(s.source);
}
inline SettleReport read_settle_report(ByteReader& in) {
  SettleReport s;
  s.performed = in.flag();
  s.settle_time_s = in.f64();
  s.criterion_met = in.flag();
  s.kinetic_energy_per_granule_J = in.f64();
  s.threshold_J = in.f64();
  s.steps = in.i64();
  s.source = in.text();
  return s;
}

// The settle report's measures of the bed (solid fraction to the cap's position), written
// after it by the formats that carry them (settled beds from version 3, checkpoints from 2).
inline void write_bed_measures(ByteWriter& out, const SettleReport& s) {
  out.f64(s.solid_fraction);
  out.f64(s.coordination_number);
  out.f64(s.largest_overlap_fraction);
  out.f64(s.floor_force_N);
  out.f64(s.ceiling_force_N);
  out.f64(s.ceiling_z_m);
  out.flag(s.end_cap_held);
  out.f64(s.press_force_N);
  out.f64(s.press_stood_s);
  out.i64(s.end_cap_held_at_step);
}
inline void read_bed_measures(ByteReader& in, SettleReport& s) {
  s.solid_fraction = in.f64();
  s.coordination_number = in.f64();
  s.largest_overlap_fraction = in.f64();
  s.floor_force_N = in.f64();
  s.ceiling_force_N = in.f64();
  s.ceiling_z_m = in.f64();
  s.end_cap_held = in.flag();
  s.press_force_N = in.f64();
  s.press_stood_s = in.f64();
  s.end_cap_held_at_step = in.i64();
}

}  // namespace granudamp
