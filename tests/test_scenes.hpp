#pragma once
// Small scenes built in code for the engine's verification tests.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <variant>

#include "engine/io/scene_json.hpp"

#include "engine/scene.hpp"
#include "engine/simulate.hpp"

namespace granudamp::testing {

// Lead (docs/model.md Table 1) and steel (docs/model.md "Granules": E = 206 GPa, nu = 0.3).
inline Material lead(double restitution = 0.04, double friction = 0.3) {
  Material m;
  m.youngs_modulus_Pa = 14.0e9;
  m.poisson_ratio = 0.39;
  m.density_kg_m3 = 11.4e3;
  m.restitution = restitution;
  m.friction = friction;
  return m;
}
inline Material steel(double restitution = 0.04, double friction = 0.3) {
  Material m = lead(restitution, friction);
  m.youngs_modulus_Pa = 2.06e11;
  m.poisson_ratio = 0.30;
  m.density_kg_m3 = 7.85e3;
  return m;
}

inline double sphere_mass(double diameter, double density) {
  const double r = diameter / 2;
  return density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

// Two equal lead spheres approaching head-on along x, each at speed/2.
inline ParticleScene head_on_pair(double speed_m_s, double restitution, NormalTension tension,
                                  double diameter_m = 3e-3) {
  ParticleScene s;
  s.materials["lead"] = lead(restitution, 0.0);
  s.effects = {false, false, false, false};
  s.contact.normal_tension = tension;
  const double gap = 1e-3 * diameter_m;
  ParticleSpec a{"lead", diameter_m, Vec3(-diameter_m / 2 - gap / 2, 0, 0),
                 Vec3(speed_m_s / 2, 0, 0), Vec3::Zero()};
  ParticleSpec b{"lead", diameter_m, Vec3(diameter_m / 2 + gap / 2, 0, 0),
                 Vec3(-speed_m_s / 2, 0, 0), Vec3::Zero()};
  s.particles = {a, b};
  return s;
}

// One lead sphere moving towards a steel plane z = 0 with normal and tangential speeds.
inline ParticleScene sphere_on_wall(double normal_speed_m_s, double tangential_speed_m_s,
                                    double restitution, double friction,
                                    double diameter_m = 3e-3) {
  ParticleScene s;
  s.materials["lead"] = lead(restitution, friction);
  s.materials["steel"] = steel(restitution, friction);
  s.effects = {false, friction > 0, friction > 0, false};
  const double gap = 1e-3 * diameter_m;
  s.particles = {ParticleSpec{"lead", diameter_m, Vec3(0, 0, diameter_m / 2 + gap),
                              Vec3(tangential_speed_m_s, 0, -normal_speed_m_s), Vec3::Zero()}};
  s.walls = {PlaneWallSpec{Vec3::Zero(), Vec3::UnitZ(), "steel"}};
  return s;
}

// Time for the pair to meet, touch and separate again, with some margin.
inline void run_through_one_contact(ParticleScene& s, double approach_speed_m_s,
                                    double contact_time_s) {
  const double gap = 1e-3 * s.particles[0].diameter_m;
  s.numerics.duration_s = 2 * gap / approach_speed_m_s + 2.0 * contact_time_s;
}

// The paper's link (docs/model.md, paper-calibrated damping) with a small bed of coarse
// granules, for fast damper tests.
inline DamperScene small_damper(int granules, double acceleration_m_s2 = 1.0) {
  DamperScene s;
  s.link.damping_Ns_per_m = 2676.485;
  s.link.length_m = 0.05;
  s.excitation.frequency_Hz = 230;
  s.excitation.acceleration_m_s2 = acceleration_m_s2;
  s.granules.count = granules;
  s.granules.diameter_m = 6e-3;
  s.granules.material = lead(0.04, 0.3);
  s.granules.friction_wall = 0.3;
  s.numerics.duration_s = 0.05;
  s.numerics.settle_max_s = 0.05;
  s.numerics.steady_state_cycles = 5;
  return s;
}

// One 2 kg granule held between the end faces, so that it cannot move axially relative to
// the link: a bed that moves rigidly with the link and dissipates nothing, so its apparent
// mass is its mass (docs/results.md "Mass and dissipation"). The link is 0.03 mm shorter
// than the 30 mm granule, which the packing file (written into `dir`) places with 0.1 % of
// its radius in each end face; the Hertz contacts then hold it with about 1 kN of preload,
// far above its inertial force (2 kg x a few m/s^2). Both moduli are 100 x steel's, so the
// granule on its two contact springs resonates near 16 kHz and its apparent mass at
// 230 Hz is m / (1 - (230 / 16000)^2), 2e-4 above m. Friction 0, no gravity; restitution 1
// by default (nothing dissipates), less where the contact mode, rung by a start on the
// prescribed rig's moving path, must die out.
inline DamperScene held_granule_scene(const std::filesystem::path& dir, double duration_s = 0.2,
                                      double restitution = 1.0) {
  const double r = 0.015, length = 2 * r - 2 * 0.93e-3 * r;
  std::ofstream(dir / "one.csv") << "0 0 " << 0.5 * length << " " << r << "\n";
  const double density = 2.0 / (4.0 / 3.0 * std::numbers::pi * r * r * r);  // 2 kg
  const std::string scene_json =
      R"({"kind":"damper","link":{"damping_Ns_per_m":2676.485,"length_m":)" +
      std::to_string(length) + R"(},"excitation":{"frequency_Hz":230,"acceleration_m_s2":1},)" +
      R"("granules":{"packing_file":")" + (dir / "one.csv").string() +
      R"(","diameter_m":0.03,"density_kg_m3":)" + std::to_string(density) +
      R"(,"youngs_modulus_Pa":2.06e13,"poisson_ratio":0.3,"restitution":)" +
      std::to_string(restitution) + "," +
      R"("friction_granule":0,"friction_wall":0},"wall":{"youngs_modulus_Pa":2.06e13},)" +
      R"("effects":{"gravity":false},"numerics":{"duration_s":)" + std::to_string(duration_s) +
      R"(,"settle_max_s":0.01}})";
  return std::get<DamperScene>(io::parse_scene(scene_json));
}

}  // namespace granudamp::testing
