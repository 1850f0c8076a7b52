#include "packing.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <tuple>

#include "error.hpp"

namespace granudamp {
namespace {

// Lattice sites sit this far apart beyond contact, so the granules start untouched.
constexpr double kLatticeGap = 0.01;      // fraction of the diameter
constexpr double kWallClearance = 0.005;  // fraction of the diameter
constexpr int kRandomFailuresToStop = 20000;
// The densest packing of equal spheres fills pi/sqrt(18) of space (Kepler's conjecture,
// proved by Hales): no press puts more granules than that into a bore.
constexpr double kDensestSolidFraction = std::numbers::pi / (3 * std::numbers::sqrt2);

bool inside_bore(const Vec3& c, double r, const LinkSpec& link, double clearance) {
  const double R = 0.5 * link.inner_diameter_m;
  return std::hypot(c.x(), c.y()) <= R - r - clearance && c.z() >= r + clearance &&
         c.z() <= link.length_m - r - clearance;
}

void sort_lowest_first(std::vector<Sphere>& s) {
  std::stable_sort(s.begin(), s.end(), [](const Sphere& a, const Sphere& b) {
    if (a.centre_m.y() != b.centre_m.y()) return a.centre_m.y() < b.centre_m.y();
    if (a.centre_m.z() != b.centre_m.z()) return a.centre_m.z() < b.centre_m.z();
    return a.centre_m.x() < b.centre_m.x();
  });
}

std::vector<Sphere> fcc_sites(const LinkSpec& link, double d) {
  // Face-centred cubic: nearest neighbours d (1 + gap) apart.
  const double a = std::numbers::sqrt2 * d * (1 + kLatticeGap);
  const double r = 0.5 * d, R = 0.5 * link.inner_diameter_m, clearance = kWallClearance * d;
  const Vec3 basis[4] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::vector<Sphere> out;
  const int nxy = static_cast<int>(std::ceil(R / a)) + 1;
  const int nz = static_cast<int>(std::ceil(link.length_m / a)) + 1;
  for (int iz = 0; iz <= nz; ++iz) {
    for (int iy = -nxy; iy <= nxy; ++iy) {
      for (int ix = -nxy; ix <= nxy; ++ix) {
        for (const Vec3& b : basis) {
          const Vec3 c((ix + b.x()) * a, (iy + b.y()) * a, r + clearance + (iz + b.z()) * a);
          if (inside_bore(c, r, link, clearance)) out.push_back({c, r});
        }
      }
    }
  }
  return out;
}

std::vector<Sphere> random_sites(const LinkSpec& link, double d, std::uint64_t seed) {
  // Random sequential insertion with a cell grid; stops after many failures in a row.
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r = 0.5 * d, R = 0.5 * link.inner_diameter_m, clearance = kWallClearance * d;
  const double min_dist = d * (1 + kLatticeGap);
  const double cell = min_dist;
  const int nx = static_cast<int>(std::ceil(2 * R / cell)) + 1;
  const int nz = static_cast<int>(std::ceil(link.length_m / cell)) + 1;
  std::vector<std::vector<int>> grid(static_cast<std::size_t>(nx) * nx * nz);
  auto cell_index = [&](const Vec3& c, int& ix, int& iy, int& iz) {
    ix = std::clamp(static_cast<int>((c.x() + R) / cell), 0, nx - 1);
    iy = std::clamp(static_cast<int>((c.y() + R) / cell), 0, nx - 1);
    iz = std::clamp(static_cast<int>(c.z() / cell), 0, nz - 1);
  };
  std::vector<Sphere> out;
  int failures = 0;
  while (failures < kRandomFailuresToStop) {
    const Vec3 c((2 * u(rng) - 1) * R, (2 * u(rng) - 1) * R, u(rng) * link.length_m);
    if (!inside_bore(c, r, link, clearance)) continue;
    int ix, iy, iz;
    cell_index(c, ix, iy, iz);
    bool free = true;
    for (int z = std::max(0, iz - 1); z <= std::min(nz - 1, iz + 1) && free; ++z)
      for (int y = std::max(0, iy - 1); y <= std::min(nx - 1, iy + 1) && free; ++y)
        for (int x = std::max(0, ix - 1); x <= std::min(nx - 1, ix + 1) && free; ++x)
          for (int k : grid[(static_cast<std::size_t>(z) * nx + y) * nx + x])
            if ((out[k].centre_m - c).squaredNorm() < min_dist * min_dist) free = false;
    if (!free) {
      ++failures;
      continue;
    }
    failures = 0;
    grid[(static_cast<std::size_t>(iz) * nx + iy) * nx + ix].push_back(
        static_cast<int>(out.size()));
    out.push_back({c, r});
  }
  return out;
}

// A uniform grid of cells one contact distance wide over the bore, rebuilt on demand, so
// that each sphere is compared with those of its own and the 26 neighbouring cells only.
class CellGrid {
 public:
  CellGrid(const LinkSpec& link, double cell_m)
      : R_(0.5 * link.inner_diameter_m),
        cell_(cell_m),
        nx_(static_cast<int>(std::ceil(2 * R_ / cell_m)) + 1),
        nz_(static_cast<int>(std::ceil(link.length_m / cell_m)) + 1),
        cells_(static_cast<std::size_t>(nx_) * nx_ * nz_) {}

  void rebuild(const std::vector<Vec3>& centres) {
    for (std::vector<int>& c : cells_) c.clear();
    for (std::size_t i = 0; i < centres.size(); ++i) cells_[index(centres[i])].push_back(int(i));
  }
  void add(const std::vector<Vec3>& centres) {
    cells_[index(centres.back())].push_back(int(centres.size() - 1));
  }

  // Calls f(j) for every sphere j in the cells around c.
  template <class F>
  void near(const Vec3& c, F&& f) const {
    int ix, iy, iz;
    cell_of(c, ix, iy, iz);
    for (int z = std::max(0, iz - 1); z <= std::min(nz_ - 1, iz + 1); ++z)
      for (int y = std::max(0, iy - 1); y <= std::min(nx_ - 1, iy + 1); ++y)
        for (int x = std::max(0, ix - 1); x <= std::min(nx_ - 1, ix + 1); ++x)
          for (int j : cells_[(static_cast<std::size_t>(z) * nx_ + y) * nx_ + x]) f(j);
  }

 private:
  void cell_of(const Vec3& c, int& ix, int& iy, int& iz) const {
    ix = std::clamp(static_cast<int>((c.x() + R_) / cell_), 0, nx_ - 1);
    iy = std::clamp(static_cast<int>((c.y() + R_) / cell_), 0, nx_ - 1);
    iz = std::clamp(static_cast<int>(c.z() / cell_), 0, nz_ - 1);
  }
  std::size_t index(const Vec3& c) const {
    int ix, iy, iz;
    cell_of(c, ix, iy, iz);
    return (static_cast<std::size_t>(iz) * nx_ + iy) * nx_ + ix;
  }
  double R_, cell_;
  int nx_, nz_;
  std::vector<std::vector<int>> cells_;
};

// A poured bed (docs/model.md "Granules"): granules are inserted at random in a layer two
// diameters deep on the bed's surface (the height below which 90 % of it lies), then the
// bed is settled by hard-sphere Monte Carlo under gravity: every granule in turn tries a
// random move of up to a tenth of a diameter each way and takes it where it stays free of
// the others and inside the bore, always if it goes down, with probability
// exp(-rise / T) if it rises, T falling from kTemperature diameters to 0 over the layer's
// rounds (annealing: the small uphill moves let a jammed arch give way). The next layer
// goes on top, until the bed holds `wanted` granules or a layer finds no room. Every move
// keeps the granules d (1 + kLatticeGap) apart, so nothing has to be pushed apart or
// dropped at the end. The settling packs more densely than random insertion (quick.json's
// 6 mm lead reaches the lattice's count); in a bore only 13 diameters wide it stops short
// of the lattice (docs/model.md: 0.82 of it for 3 mm lead in the default bore).
std::vector<Sphere> poured_sites(const LinkSpec& link, double d, std::uint64_t seed,
                                 std::size_t wanted) {
  constexpr int kInsertTries = 4000;    // random tries per layer after the last success
  constexpr int kSettleRounds = 200;    // moves tried per granule and layer
  constexpr double kStep = 0.1;         // the largest move along each axis, a fraction of d
  constexpr double kTemperature = 0.1;  // the first rounds' T, a fraction of d
  constexpr double kSurface = 0.9;      // a layer starts where this fraction of the bed lies
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r = 0.5 * d, R = 0.5 * link.inner_diameter_m, clearance = kWallClearance * d;
  const double distance = d * (1 + kLatticeGap), step = kStep * d;
  // Cells one move wider than the distance: a granule moved since the last rebuild is
  // still found from its old cell.
  CellGrid grid(link, distance + step);
  std::vector<Vec3> c;
  auto free_at = [&](const Vec3& p, std::size_t self) {
    if (!inside_bore(p, r, link, clearance)) return false;
    bool free = true;
    grid.near(p, [&](int j) {
      if (static_cast<std::size_t>(j) != self &&
          (c[static_cast<std::size_t>(j)] - p).squaredNorm() < distance * distance) {
        free = false;
      }
    });
    return free;
  };
  std::vector<double> heights;
  while (c.size() < wanted) {
    double layer_bottom = -R;
    if (!c.empty()) {
      heights.clear();
      for (const Vec3& p : c) heights.push_back(p.y());
      const auto surface =
          heights.begin() + static_cast<std::ptrdiff_t>(kSurface * double(heights.size() - 1));
      std::nth_element(heights.begin(), surface, heights.end());
      layer_bottom = *surface;
    }
    if (layer_bottom > R - r - clearance) break;
    const double layer_top = layer_bottom + 2 * d;
    grid.rebuild(c);
    const std::size_t before = c.size();
    for (int failures = 0; failures < kInsertTries && c.size() < wanted;) {
      const Vec3 p((2 * u(rng) - 1) * R, layer_bottom + u(rng) * (layer_top - layer_bottom),
                   u(rng) * link.length_m);
      if (!free_at(p, c.size())) {
        ++failures;
        continue;
      }
      failures = 0;
      c.push_back(p);
      grid.add(c);
    }
    if (c.size() == before) break;
    for (int round = 0; round < kSettleRounds; ++round) {
      const double temperature_m = kTemperature * d * (1.0 - double(round) / kSettleRounds);
      grid.rebuild(c);
      for (std::size_t i = 0; i < c.size(); ++i) {
        const Vec3 p = c[i] + step * Vec3(2 * u(rng) - 1, 2 * u(rng) - 1, 2 * u(rng) - 1);
        const double rise_m = p.y() - c[i].y();
        const bool taken = rise_m <= 0 || u(rng) < std::exp(-rise_m / temperature_m);
        if (taken && free_at(p, i)) c[i] = p;
      }
    }
  }
  std::vector<Sphere> out;
  out.reserve(c.size());
  for (const Vec3& p : c) out.push_back({p, r});
  return out;
}

}  // namespace

std::vector<Sphere> packing_sites(const LinkSpec& link, double d, PackingMethod method,
                                  std::uint64_t seed) {
  std::vector<Sphere> s;
  switch (method) {
    case PackingMethod::lattice:
      s = fcc_sites(link, d);
      break;
    case PackingMethod::random:
      s = random_sites(link, d, seed);
      break;
    // A pressed bed's count is not bounded by these sites (pressed_column builds it); its
    // fill ratio 1.0 is the lattice's count.
    case PackingMethod::pressed:
      s = fcc_sites(link, d);
      break;
    // As many as the lattice places, so that fill ratio 1.0 is the same mass either way.
    case PackingMethod::poured:
      s = poured_sites(link, d, seed, fcc_sites(link, d).size());
      break;
  }
  sort_lowest_first(s);
  return s;
}

int packing_capacity(const LinkSpec& link, double diameter_m, PackingMethod method,
                     std::uint64_t seed) {
  // The lattice does not depend on the seed, and a poured or pressed bed's capacity (its
  // fill ratio 1.0) is the lattice's.
  if (method != PackingMethod::random) seed = 0;
  if (method != PackingMethod::random) method = PackingMethod::lattice;
  // A sweep checks every job and most share a geometry: the answers are kept (a few
  // hundred bytes each).
  using Key = std::tuple<double, double, double, int, std::uint64_t>;
  static std::mutex mutex;
  static std::map<Key, int> known;
  const Key key{link.inner_diameter_m, link.length_m, diameter_m, static_cast<int>(method), seed};
  {
    const std::lock_guard lock(mutex);
    if (const auto it = known.find(key); it != known.end()) return it->second;
  }
  const int capacity = static_cast<int>(packing_sites(link, diameter_m, method, seed).size());
  const std::lock_guard lock(mutex);
  if (known.size() > 4096) known.clear();
  known.emplace(key, capacity);
  return capacity;
}

bool packing_capacity_is_bound(PackingMethod method) {
  return method == PackingMethod::poured;
}

std::string packing_name(PackingMethod method) {
  switch (method) {
    case PackingMethod::lattice:
      return "lattice";
    case PackingMethod::random:
      return "random";
    case PackingMethod::poured:
      return "poured";
    case PackingMethod::pressed:
      return "pressed";
  }
  return "?";
}

namespace {

double granule_volume_m3(double diameter_m) {
  const double r = 0.5 * diameter_m;
  return 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

// What bounds a count, in a refusal's words.
enum class Bound { sites, lattice_for_pouring, densest_packing };

int requested_count(const GranulesSpec& g, int most, Bound bound) {
  const double granule_mass = g.material.density_kg_m3 * granule_volume_m3(g.diameter_m);
  // A density or diameter so small that a granule's mass is not a normal double would
  // make any mass_kg an overflowing count.
  if (!(granule_mass >= std::numeric_limits<double>::min()) || !std::isfinite(granule_mass)) {
    throw Error(ErrorKind::refused, "/granules/density_kg_m3",
                "gives granules of " + number_text(granule_mass) + " kg each (density_kg_m3 " +
                    number_text(g.material.density_kg_m3) + ", diameter_m " +
                    number_text(g.diameter_m) + "), not a usable mass",
                "a density and diameter whose granule mass is between 2.2e-308 and 1.8e308 kg; "
                "lead is 11400 kg/m^3");
  }
  // Counted in double and compared with `most` before rounding: 1e300 kg is a count no
  // integer holds, refused here rather than wrapped to 0 (the bare link).
  double count = 0;
  std::string pointer, asked;
  if (g.count) {
    count = *g.count;
    pointer = "/granules/count";
    asked = std::to_string(*g.count) + " granules";
  } else if (g.mass_kg) {
    count = std::round(*g.mass_kg / granule_mass);
    pointer = "/granules/mass_kg";
    asked = number_text(*g.mass_kg) + " kg (" + number_text(count) + " granules of " +
            number_text(granule_mass) + " kg)";
  } else if (g.fill_ratio) {
    count = std::round(*g.fill_ratio * most);
    pointer = "/granules/fill_ratio";
    asked = "fill ratio " + number_text(*g.fill_ratio);
  }
  if (!(count <= most)) {
    const std::string most_text = std::to_string(most) + " granules (" +
                                  number_text(most * granule_mass) + " kg";
    if (bound == Bound::densest_packing) {
      throw Error(pointer, asked + " do not fit in this link: no packing of equal spheres fills "
                                   "more than pi/sqrt(18) = 0.7405 of the bore (Kepler's bound), " +
                               most_text + "); the press refuses sooner, where a granule overlap "
                                           "passes 1 % of the diameter");
    }
    const std::string because =
        bound == Bound::lattice_for_pouring
            ? "; that is the lattice's count, which a poured bed may not reach (3 mm lead in a "
              "40 mm bore: about 0.82 of it); what it holds is counted when the job pours it"
            : "";
    throw Error(pointer, asked + " do not fit in this link: the " + packing_name(g.packing) +
                             " packing places at most " + most_text + ", fill_ratio 1.0)" +
                             because + (g.packing == PackingMethod::lattice
                                            ? "; packing \"pressed\" presses more into the rod"
                                            : ""));
  }
  return static_cast<int>(count);
}

}  // namespace

int requested_granule_count(const GranulesSpec& g, int most) {
  return requested_count(g, most, Bound::sites);
}

int densest_granule_count(const LinkSpec& link, double diameter_m) {
  const double R = 0.5 * link.inner_diameter_m;
  const double bore_m3 = std::numbers::pi * R * R * link.length_m;
  return static_cast<int>(
      std::min(2e9, std::floor(kDensestSolidFraction * bore_m3 / granule_volume_m3(diameter_m))));
}

void check_end_cap_preload(const GranulesSpec& g) {
  if (g.end_cap_preload_N && *g.end_cap_preload_N > 0 &&
      (g.packing != PackingMethod::pressed || !g.packing_file.empty())) {
    throw Error(ErrorKind::refused, "/granules/end_cap_preload_N",
                "presses an end cap in, which only packing \"pressed\" does (this scene's bed: " +
                    (g.packing_file.empty() ? "packing \"" + packing_name(g.packing) + "\""
                                            : "a packing file") +
                    ")",
                "packing \"pressed\" with count, mass_kg or fill_ratio, or no end_cap_preload_N");
  }
}

int requested_granule_count(const DamperScene& s) {
  const GranulesSpec& g = s.granules;
  check_end_cap_preload(g);
  const int most = packing_capacity(s.link, g.diameter_m, g.packing, s.numerics.seed);
  if (g.packing != PackingMethod::pressed) {
    return requested_count(g, most, packing_capacity_is_bound(g.packing)
                                        ? Bound::lattice_for_pouring
                                        : Bound::sites);
  }
  // Pressed: at least the lattice's count (a full rod; fill_ratio 1.0 is that count), at
  // most Kepler's bound.
  const int count = g.fill_ratio ? static_cast<int>(std::round(*g.fill_ratio * most))
                                 : requested_count(g, densest_granule_count(s.link, g.diameter_m),
                                                   Bound::densest_packing);
  if (count < most) {
    const std::string pointer =
        g.count ? "/granules/count" : g.mass_kg ? "/granules/mass_kg" : "/granules/fill_ratio";
    throw Error(ErrorKind::refused, pointer,
                "asks for " + std::to_string(count) +
                    " granules, fewer than fill a rod: packing \"pressed\" presses a full rod",
                "at least the lattice's " + std::to_string(most) +
                    " granules (fill_ratio 1.0), or packing lattice, random or poured for a rod "
                    "filled in part");
  }
  return count;
}

PressedColumn pressed_column(const LinkSpec& link, double diameter_m, int count) {
  PressedColumn column;
  column.column_length_m = link.length_m;
  std::vector<Sphere> sites = fcc_sites(link, diameter_m);
  if (static_cast<int>(sites.size()) < count) {
    // The lattice of a bore long enough for `count`, filled from the floor cap up.
    LinkSpec longer = link;
    do {
      longer.length_m *= 1.05 * count / std::max<double>(1.0, double(sites.size()));
      sites = fcc_sites(longer, diameter_m);
    } while (static_cast<int>(sites.size()) < count);
    std::stable_sort(sites.begin(), sites.end(), [](const Sphere& a, const Sphere& b) {
      return a.centre_m.z() < b.centre_m.z();
    });
    sites.resize(static_cast<std::size_t>(count));
    for (const Sphere& sp : sites) {
      column.column_length_m = std::max(column.column_length_m,
                                        sp.centre_m.z() + sp.radius_m + kWallClearance * diameter_m);
    }
  }
  sites.resize(std::min(sites.size(), static_cast<std::size_t>(count)));
  sort_lowest_first(sites);
  column.spheres = std::move(sites);
  return column;
}

namespace {

// The numbers of a data line ("x y z r", "id x y z r"; commas or blanks between), or
// nullopt if some field is not a finite number.
std::optional<std::vector<double>> line_numbers(std::string line) {
  std::replace(line.begin(), line.end(), ',', ' ');
  std::istringstream fields(line);
  std::vector<double> v;
  for (std::string field; fields >> field;) {
    double x = 0;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), x);
    if (ec != std::errc() || end != field.data() + field.size() || !std::isfinite(x)) {
      return std::nullopt;
    }
    v.push_back(x);
  }
  return v;
}

}  // namespace

// A LAMMPS dump (ITEM: lines; its data follows ITEM: ATOMS) or CSV/blank-separated lines
// with an optional header: the lines before the data, blank lines and #-comments are
// skipped. Every data line must be 4 or 5 finite numbers: a line that is not is refused
// with its number, never dropped (the run would go on with fewer granules).
std::vector<Sphere> read_packing(std::istream& in, const std::string& path, const LinkSpec& link) {
  std::vector<Sphere> out;
  std::string line;
  int line_no = 0;
  bool in_lammps_header = false;  // inside ITEM: sections before ITEM: ATOMS
  bool header_allowed = true;     // a first line of words (x,y,z,radius) is a header
  while (std::getline(in, line)) {
    ++line_no;
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    if (line.compare(first, 5, "ITEM:") == 0) {
      in_lammps_header = line.compare(first, 11, "ITEM: ATOMS") != 0;
      header_allowed = false;
      continue;
    }
    if (in_lammps_header) continue;
    const std::optional<std::vector<double>> v = line_numbers(line);
    const bool is_words = !std::isdigit(static_cast<unsigned char>(line[first])) &&
                          line[first] != '-' && line[first] != '+' && line[first] != '.';
    if (!v && is_words && header_allowed && out.empty()) {
      header_allowed = false;
      continue;
    }
    if (!v || (v->size() != 4 && v->size() != 5)) {
      throw Error(ErrorKind::refused, "/granules/packing_file",
                  path + ":" + std::to_string(line_no) + ": not a sphere",
                  "x y z radius, or id x y z radius, as finite numbers in m separated by "
                  "blanks or commas; # starts a comment");
    }
    header_allowed = false;
    const std::size_t o = v->size() - 4;
    const Sphere s{Vec3((*v)[o], (*v)[o + 1], (*v)[o + 2]), (*v)[o + 3]};
    if (!(s.radius_m > 0) || !inside_bore(s.centre_m, s.radius_m, link, -1e-3 * s.radius_m)) {
      throw Error(ErrorKind::refused, "/granules/packing_file",
                  path + ":" + std::to_string(line_no) + ": sphere is not inside the link",
                  "radius > 0, centre within the bore r <= D/2 - radius and radius <= z <= "
                  "L - radius");
    }
    out.push_back(s);
  }
  if (in.bad()) throw Error("/granules/packing_file", "cannot read '" + path + "'");
  if (out.empty()) throw Error("/granules/packing_file", "no spheres found in '" + path + "'");
  return out;
}

std::vector<Sphere> read_packing_file(const std::string& path, const LinkSpec& link) {
  std::ifstream in(path);
  if (!in) throw Error("/granules/packing_file", "cannot open '" + path + "'");
  return read_packing(in, path, link);
}

}  // namespace granudamp
