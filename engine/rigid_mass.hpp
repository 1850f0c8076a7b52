#pragma once
// The share of a damper's effect that is only added mass (docs/results.md "Mass and
// dissipation"). A bed that moved rigidly with the link and dissipated nothing would
// still lower the transmissibility near resonance, because the link is heavier: the
// closed form of the link model with the bed's mass added to the link's tells that part
// apart from what the granules dissipate.
#include "result.hpp"
#include "scene.hpp"

namespace granudamp {

// Transmissibility (dB) of the link model of `link` with `added_mass_kg` moving rigidly
// with the link: the bare closed form (bare_transmissibility_dB, docs/scenes.md "link")
// with m0 replaced by m0 + added_mass_kg. 0 dB for the prescribed model (z1 = z2).
double rigid_mass_transmissibility_dB(const LinkSpec& link, double frequency_Hz,
                                      double added_mass_kg);

// Fills the result's rigid-mass fields from its granule mass:
//   rigid_mass_transmissibility_dB  the link + bed as one rigid body
//   rigid_mass_damping_effect_dB    bare - rigid-mass transmissibility
//   dissipative_damping_effect_dB   damping_effect_dB - rigid_mass_damping_effect_dB
void add_rigid_mass_split(const LinkSpec& link, DamperResult& result);

}  // namespace granudamp
