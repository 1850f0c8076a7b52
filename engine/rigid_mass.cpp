#include "rigid_mass.hpp"

#include "simulate.hpp"

namespace granudamp {

double rigid_mass_transmissibility_dB(const LinkSpec& link, double frequency_Hz,
                                      double added_mass_kg) {
  LinkSpec heavier = link;
  heavier.mass_kg += added_mass_kg;
  return bare_transmissibility_dB(heavier, frequency_Hz);
}

void add_rigid_mass_split(const LinkSpec& link, DamperResult& result) {
  result.rigid_mass_transmissibility_dB =
      rigid_mass_transmissibility_dB(link, result.frequency_Hz, result.granule_mass_kg);
  result.rigid_mass_damping_effect_dB =
      result.bare_transmissibility_dB - result.rigid_mass_transmissibility_dB;
  result.dissipative_damping_effect_dB =
      result.damping_effect_dB - result.rigid_mass_damping_effect_dB;
}

}  // namespace granudamp
