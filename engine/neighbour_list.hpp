#pragma once
// Verlet neighbour list built from a cell grid: pairs (i, j > i) closer than
// r_i + r_j + skin. Rebuilt only when some particle has moved more than half the skin
// since the last build, so the list always holds every pair that can touch. Cost per
// build is linear in the particle count; contact histories are carried across builds.
#include <vector>

#include "contact/friction.hpp"

namespace granudamp {

class NeighbourList {
 public:
  // Rebuilds the list if needed; returns true if it did.
  bool update(const std::vector<Vec3>& position_m, const std::vector<double>& radius_m,
              double skin_m);
  // Forces a rebuild at the next update (after particles were moved by hand).
  void invalidate() { valid_ = false; }
  // Whether a history is kept per pair (the tangential spring, contact events); without
  // one history() stays empty. Changing it forces a rebuild.
  void keep_history(bool keep) {
    if (keep != keep_history_) valid_ = false;
    keep_history_ = keep;
  }
  bool keeps_history() const { return keep_history_; }

  // CSR layout: the neighbours of i are neighbour[start[i] .. start[i+1]), ascending.
  const std::vector<int>& start() const { return start_; }
  const std::vector<int>& neighbour() const { return neighbour_; }
  std::vector<ContactHistory>& history() { return history_; }
  const std::vector<ContactHistory>& history() const { return history_; }
  long builds() const { return builds_; }

  // The list's whole state, for a checkpoint (engine/checkpoint.hpp): a list restored
  // from it rebuilds at the same steps and keeps the same histories as the one it came
  // from (the scratch arrays below carry nothing from one build to the next).
  struct State {
    bool valid = false;
    long builds = 0;
    std::vector<Vec3> reference_position_m;
    std::vector<int> start, neighbour;
    std::vector<ContactHistory> history;
  };
  State state() const { return {valid_, builds_, reference_position_m_, start_, neighbour_, history_}; }
  void restore(State s) {
    valid_ = s.valid;
    builds_ = s.builds;
    reference_position_m_ = std::move(s.reference_position_m);
    start_ = std::move(s.start);
    neighbour_ = std::move(s.neighbour);
    history_ = std::move(s.history);
  }

 private:
  void build(const std::vector<Vec3>& position_m, const std::vector<double>& radius_m,
             double skin_m);

  bool valid_ = false;
  bool keep_history_ = true;
  long builds_ = 0;
  std::vector<Vec3> reference_position_m_;
  std::vector<int> start_, neighbour_;
  std::vector<ContactHistory> history_;
  // scratch, kept to avoid reallocating on every build
  std::vector<int> old_start_, old_neighbour_;
  std::vector<ContactHistory> old_history_;
  std::vector<int> cell_start_, cell_particles_;
};

}  // namespace granudamp
