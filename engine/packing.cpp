#include "packing.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "error.hpp"

namespace granudamp {
namespace {

// Lattice sites sit this far apart beyond contact, so the granules start untouched.
constexpr double kLatticeGap = 0.01;   // fraction of the diameter
constexpr double kWallClearance = 0.005;  // fraction of the diameter
constexpr int kRandomFailuresToStop = 20000;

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
    grid[(static_cast<std::size_t>(iz) * nx + iy) * nx + ix].push_back(static_cast<int>(out.size()));
    out.push_back({c, r});
  }
  return out;
}

}  // namespace

std::vector<Sphere> packing_sites(const LinkSpec& link, double d, PackingMethod method,
                                  std::uint64_t seed) {
  std::vector<Sphere> s = method == PackingMethod::lattice ? fcc_sites(link, d)
                                                           : random_sites(link, d, seed);
  sort_lowest_first(s);
  return s;
}

int requested_granule_count(const GranulesSpec& g, int most) {
  const double r = 0.5 * g.diameter_m;
  const double granule_mass = g.material.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  long count = 0;
  std::string pointer, asked;
  if (g.count) {
    count = *g.count;
    pointer = "/granules/count";
    asked = std::to_string(count) + " granules";
  } else if (g.mass_kg) {
    count = std::lround(*g.mass_kg / granule_mass);
    pointer = "/granules/mass_kg";
    asked = number_text(*g.mass_kg) + " kg (" + std::to_string(count) + " granules of " +
            number_text(granule_mass) + " kg)";
  } else if (g.fill_ratio) {
    count = std::lround(*g.fill_ratio * most);
    pointer = "/granules/fill_ratio";
    asked = "fill ratio " + number_text(*g.fill_ratio);
  }
  if (count > most) {
    throw Error(pointer, asked + " do not fit in this link: the " +
                             std::string(g.packing == PackingMethod::lattice ? "lattice" : "random") +
                             " packing places at most " + std::to_string(most) + " granules (" +
                             number_text(most * granule_mass) + " kg, fill_ratio 1.0)");
  }
  return static_cast<int>(count);
}

std::vector<Sphere> read_packing_file(const std::string& path, const LinkSpec& link) {
  std::ifstream in(path);
  if (!in) throw Error("/granules/packing_file", "cannot open '" + path + "'");
  std::vector<Sphere> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream fields(line);
    std::vector<double> v;
    double x;
    while (fields >> x) v.push_back(x);
    if (!fields.eof() || (v.size() != 4 && v.size() != 5)) continue;  // header or comment
    const std::size_t o = v.size() - 4;
    const Sphere s{Vec3(v[o], v[o + 1], v[o + 2]), v[o + 3]};
    if (!(s.radius_m > 0) || !inside_bore(s.centre_m, s.radius_m, link, -1e-3 * s.radius_m)) {
      throw Error("/granules/packing_file",
                  path + ":" + std::to_string(line_no) +
                      ": sphere is not inside the link (accepted: radius > 0, centre within "
                      "the bore r <= D/2 - radius and radius <= z <= L - radius)");
    }
    out.push_back(s);
  }
  if (out.empty()) throw Error("/granules/packing_file", "no spheres found in '" + path + "'");
  return out;
}

}  // namespace granudamp
