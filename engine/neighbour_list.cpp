#include "neighbour_list.hpp"

#include <algorithm>
#include <cmath>

namespace granudamp {

bool NeighbourList::update(const std::vector<Vec3>& position_m, const std::vector<double>& radius_m,
                           double skin_m) {
  const std::size_t n = position_m.size();
  if (valid_ && reference_position_m_.size() == n) {
    const double limit2 = 0.25 * skin_m * skin_m;
    bool moved = false;
    for (std::size_t i = 0; i < n && !moved; ++i) {
      moved = (position_m[i] - reference_position_m_[i]).squaredNorm() > limit2;
    }
    if (!moved) return false;
  }
  build(position_m, radius_m, skin_m);
  return true;
}

void NeighbourList::build(const std::vector<Vec3>& position_m, const std::vector<double>& radius_m,
                          double skin_m) {
  const int n = static_cast<int>(position_m.size());
  std::swap(old_start_, start_);
  std::swap(old_neighbour_, neighbour_);
  std::swap(old_history_, history_);
  const bool have_old = keep_history_ && static_cast<int>(old_start_.size()) == n + 1 &&
                        old_history_.size() == old_neighbour_.size();
  start_.assign(n + 1, 0);
  neighbour_.clear();
  history_.clear();
  reference_position_m_ = position_m;
  valid_ = true;
  ++builds_;
  if (n == 0) return;

  double max_radius = 0;
  Vec3 lo = position_m[0], hi = position_m[0];
  for (int i = 0; i < n; ++i) {
    max_radius = std::max(max_radius, radius_m[i]);
    lo = lo.cwiseMin(position_m[i]);
    hi = hi.cwiseMax(position_m[i]);
  }
  const double cell = 2 * max_radius + skin_m;
  int dims[3];
  long cells = 1;
  for (int d = 0; d < 3; ++d) {
    dims[d] = std::max(1, static_cast<int>((hi[d] - lo[d]) / cell) + 1);
    // Keep the grid bounded if a particle strays far; correctness does not depend on it.
    dims[d] = std::min(dims[d], 1024);
    cells *= dims[d];
  }
  auto cell_of = [&](const Vec3& x, int d) {
    return std::clamp(static_cast<int>((x[d] - lo[d]) / cell), 0, dims[d] - 1);
  };
  std::vector<int> particle_cell(n);
  cell_start_.assign(cells + 1, 0);
  for (int i = 0; i < n; ++i) {
    const Vec3& x = position_m[i];
    particle_cell[i] = (cell_of(x, 2) * dims[1] + cell_of(x, 1)) * dims[0] + cell_of(x, 0);
    ++cell_start_[particle_cell[i] + 1];
  }
  for (long c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_particles_.resize(n);
  {
    std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (int i = 0; i < n; ++i) cell_particles_[fill[particle_cell[i]]++] = i;
  }

  std::vector<int> found;
  for (int i = 0; i < n; ++i) {
    const Vec3& xi = position_m[i];
    const int cx = cell_of(xi, 0), cy = cell_of(xi, 1), cz = cell_of(xi, 2);
    found.clear();
    for (int z = std::max(cz - 1, 0); z <= std::min(cz + 1, dims[2] - 1); ++z) {
      for (int y = std::max(cy - 1, 0); y <= std::min(cy + 1, dims[1] - 1); ++y) {
        for (int x = std::max(cx - 1, 0); x <= std::min(cx + 1, dims[0] - 1); ++x) {
          const long c = (static_cast<long>(z) * dims[1] + y) * dims[0] + x;
          for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
            const int j = cell_particles_[k];
            if (j <= i) continue;
            const double reach = radius_m[i] + radius_m[j] + skin_m;
            if ((position_m[j] - xi).squaredNorm() < reach * reach) found.push_back(j);
          }
        }
      }
    }
    std::sort(found.begin(), found.end());
    // Carry histories over: both old and new neighbour rows are ascending, so merge.
    neighbour_.insert(neighbour_.end(), found.begin(), found.end());
    if (keep_history_) {
      int o = have_old ? old_start_[i] : 0;
      const int o_end = have_old ? old_start_[i + 1] : 0;
      for (int j : found) {
        while (o < o_end && old_neighbour_[o] < j) ++o;
        history_.push_back(o < o_end && old_neighbour_[o] == j ? old_history_[o]
                                                               : ContactHistory{});
      }
    }
    start_[i + 1] = static_cast<int>(neighbour_.size());
  }
}

}  // namespace granudamp
