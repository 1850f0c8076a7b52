#pragma once
// Initial granule positions inside the link (docs/model.md "Granules"): a lattice, random
// sequential insertion, a bed poured in layers and settled, or a packing file written by
// another code.
#include <istream>
#include <string>
#include <vector>

#include "scene.hpp"

namespace granudamp {

struct Sphere {
  Vec3 centre_m;
  double radius_m;
};

// Every site the generator can place granules of this diameter on in the bore
// (lowest first, so a partial fill starts as a bed on the bottom of the tube).
std::vector<Sphere> packing_sites(const LinkSpec& link, double diameter_m, PackingMethod method,
                                  std::uint64_t seed);

// The most granules of this diameter the generator places in the bore, without pouring:
// exact for the lattice and random insertion (the sites, counted once per geometry and
// seed, and remembered), and the lattice's count for a poured bed. Pouring a paper-scale
// bed takes about half a minute, too long for a check at submission or a plan; the pour
// stops at or below the lattice's count (poured_sites), and a request above what it
// really holds is refused by requested_granule_count when the job pours its bed.
int packing_capacity(const LinkSpec& link, double diameter_m, PackingMethod method,
                     std::uint64_t seed);

// Whether packing_capacity is only a bound on what this method places (a poured bed: the
// lattice's count), not the count itself. The check, the planner and the run ask this.
bool packing_capacity_is_bound(PackingMethod method);

// The scene word for a packing method ("lattice", "random", "poured").
std::string packing_name(PackingMethod method);

// How many granules a scene asks for: its count, mass / granule mass, or fill ratio x
// the most that fit. Throws Error (naming the most that fit) if they cannot be placed.
int requested_granule_count(const GranulesSpec& granules, int most_that_fit);

// The same against packing_capacity, without building the bed: what a check or a plan can
// know. For a poured bed the bound is the lattice's count, and a refusal says so.
int requested_granule_count(const DamperScene& scene);

// Refuses an end_cap_preload_N on a bed that is not pressed (Error naming the field).
void check_end_cap_preload(const GranulesSpec& granules);

// The most granules of this diameter any packing of equal spheres holds in the bore:
// pi/sqrt(18) of its volume (Kepler's bound).
int densest_granule_count(const LinkSpec& link, double diameter_m);

// A pressed bed's starting column (docs/model.md "A pressed bed"): `count` granules on
// the lattice of a bore as long as they need (at least link.length_m), filled from the
// floor cap up; column_length_m is where the ceiling end cap starts, link.length_m when
// the rod's own lattice holds them.
struct PressedColumn {
  std::vector<Sphere> spheres;
  double column_length_m = 0;
};
PressedColumn pressed_column(const LinkSpec& link, double diameter_m, int count);

// Reads "x y z radius" per line (CSV or whitespace; a leading id column, as in a LAMMPS
// `write_dump custom id x y z radius`, is recognised; a header line, LAMMPS ITEM: sections
// and #-comments are skipped). Throws Error with the line number on a malformed or
// misplaced sphere.
std::vector<Sphere> read_packing_file(const std::string& path, const LinkSpec& link);
// The same from a stream; `origin` names it in messages (the file's path).
std::vector<Sphere> read_packing(std::istream& in, const std::string& origin, const LinkSpec& link);

}  // namespace granudamp
