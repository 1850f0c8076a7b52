#pragma once
// Particle snapshots for ParaView: one XML PolyData file per snapshot (snapshot_000000.vtp,
// snapshot_000001.vtp, ...; ASCII) with the point data velocity_m_s, radius_m and
// contact_count, and snapshots.pvd, the collection that lists them with their times so
// ParaView opens the run as one time series.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "engine/simulate.hpp"

namespace granudamp::io {

class SnapshotWriter {
 public:
  // Creates `directory` if needed. Throws granudamp::Error if it cannot.
  explicit SnapshotWriter(std::filesystem::path directory);
  SnapshotWriter(const SnapshotWriter&) = delete;
  SnapshotWriter& operator=(const SnapshotWriter&) = delete;
  // Writes the collection if a snapshot came after the last finish(); never throws.
  ~SnapshotWriter();

  // Writes the next snapshot file; usable as RunOptions::on_snapshot.
  void write(const Snapshot& snapshot);
  // Writes snapshots.pvd listing the snapshots so far.
  void finish();

  const std::filesystem::path& directory() const { return directory_; }
  std::size_t count() const { return times_.size(); }

 private:
  std::filesystem::path directory_;
  std::vector<std::pair<double, std::string>> times_;  // time, file name
  bool collection_current_ = false;
};

}  // namespace granudamp::io
