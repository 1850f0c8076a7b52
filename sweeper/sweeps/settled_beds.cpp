#include "sweeper/sweeps/settled_beds.hpp"

#include <cstdint>

#include "engine/byte_codec.hpp"
#include "engine/error.hpp"

namespace granudamp::sweeper {
namespace {

// Bump when SettledBed or SettleReport change shape: an unknown blob is then refused (and
// the bed settled again) rather than misread. Version 2 appends the contact histories,
// version 3 the bed's measures (solid fraction, end cap forces and position); a version-1
// blob still loads, as a bed without histories, and versions 1 and 2 without measures
// (their cap at the link's length, as every bed then had it).
constexpr std::string_view kMagic = "granudamp-settled-bed 3\n";
constexpr std::string_view kMagicWithoutMeasures = "granudamp-settled-bed 2\n";
constexpr std::string_view kMagicWithoutContacts = "granudamp-settled-bed 1\n";

}  // namespace

std::string encode_settled_bed(const SettledBed& bed) {
  ByteWriter w;
  w.out = kMagic;
  const std::size_t n = bed.radius_m.size();
  w.u64(n);
  w.vectors(bed.position_m);
  w.vectors(bed.velocity_m_s);
  w.vectors(bed.angular_velocity_rad_s);
  for (double r : bed.radius_m) w.f64(r);
  write_settle_report(w, bed.settle);
  w.f64(bed.end_time_s);
  w.i64(bed.steps);
  w.f64(bed.wall_time_s);
  w.u64(bed.contacts.size());
  for (const SettledContact& c : bed.contacts) {
    w.i64(c.a);
    w.i64(c.b);
    w.vector(c.tangential_displacement_m);
    w.f64(c.overlap_m);
  }
  write_bed_measures(w, bed.settle);
  return std::move(w.out);
}

SettledBed decode_settled_bed(std::string_view blob) {
  const bool with_measures = blob.starts_with(kMagic);
  const bool with_contacts = with_measures || blob.starts_with(kMagicWithoutMeasures);
  if (!with_contacts && !blob.starts_with(kMagicWithoutContacts)) {
    throw Error(ErrorKind::failed, "", "a stored settled bed is of another format (expected " +
                        std::string(kMagic.substr(0, kMagic.size() - 1)) + ")");
  }
  ByteReader r(blob.substr(kMagic.size()), "a stored settled bed");
  SettledBed bed;
  const std::uint64_t n = r.u64();
  if (n > blob.size() / 80) throw Error(ErrorKind::failed, "", "a stored settled bed is truncated");
  bed.position_m = r.vectors(n);
  bed.velocity_m_s = r.vectors(n);
  bed.angular_velocity_rad_s = r.vectors(n);
  bed.radius_m.resize(n);
  for (double& radius : bed.radius_m) radius = r.f64();
  bed.settle = read_settle_report(r);
  bed.end_time_s = r.f64();
  bed.steps = r.i64();
  bed.wall_time_s = r.f64();
  if (with_contacts) {
    const std::uint64_t contacts = r.u64();
    if (contacts > blob.size() / 48) throw Error(ErrorKind::failed, "", "a stored settled bed is truncated");
    bed.contacts.resize(contacts);
    for (SettledContact& c : bed.contacts) {
      c.a = static_cast<int>(r.i64());
      c.b = static_cast<int>(r.i64());
      c.tangential_displacement_m = r.vector();
      c.overlap_m = r.f64();
      if (c.a < 0 || c.a >= static_cast<long>(n) || c.b >= static_cast<long>(n) || c.b < -3 ||
          (c.b >= 0 && c.b <= c.a)) {
        throw Error(ErrorKind::failed, "", "a stored settled bed names a contact of granules it does not hold");
      }
    }
  }
  if (with_measures) read_bed_measures(r, bed.settle);
  if (!r.done()) throw Error(ErrorKind::failed, "", "a stored settled bed has trailing bytes");
  return bed;
}

std::shared_ptr<const SettledBed> SettledBedCache::get(const std::string& key,
                                                       results::Store& store,
                                                       const std::function<SettledBed()>& settle) {
  std::shared_ptr<Entry> entry;
  {
    const std::lock_guard lock(mutex_);
    auto& slot = entries_[key];
    if (!slot) {
      if (entries_.size() > kMaxInMemory) {
        for (auto it = entries_.begin(); it != entries_.end();) {
          // An entry in use elsewhere (settling, or its bed being read) stays.
          it = it->first != key && it->second.use_count() == 1 ? entries_.erase(it) : ++it;
        }
      }
      slot = std::make_shared<Entry>();
    }
    entry = slot;
  }
  const std::lock_guard settling(entry->settling);
  if (entry->bed) {
    const std::lock_guard lock(mutex_);
    ++counts_.from_memory;
    return entry->bed;
  }
  if (const std::optional<std::string> blob = store.settled_beds().find(key)) {
    try {
      entry->bed = std::make_shared<const SettledBed>(decode_settled_bed(*blob));
      const std::lock_guard lock(mutex_);
      ++counts_.from_store;
      return entry->bed;
    } catch (const Error&) {
      // Another format or damaged: settle again and replace it.
    }
  }
  auto bed = std::make_shared<const SettledBed>(settle());
  store.settled_beds().put(key, encode_settled_bed(*bed));
  entry->bed = bed;
  const std::lock_guard lock(mutex_);
  ++counts_.settled;
  return bed;
}

SettledBedCache::Counts SettledBedCache::counts() const {
  const std::lock_guard lock(mutex_);
  return counts_;
}

}  // namespace granudamp::sweeper
