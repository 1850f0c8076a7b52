#pragma once
// The scene word `restitution` turned into Tsuji's alpha (docs/contact-laws.md
// "Restitution and alpha"), from the dimensionless impact equation of a normal law
// F_e = k delta^p with Tsuji's c_n = alpha sqrt(m* F_e/delta):
// x'' = -x^p - alpha x^((p-1)/2) x', independent of speed and material (Hertz: p = 1.5,
// x'' = -x^1.5 - alpha x^0.25 x'; the linear spring: p = 1). Only power laws have a
// speed-independent map; a normal law of another shape would need its own.
namespace granudamp {

enum class NormalTension;

// Tsuji alpha giving restitution e in a two-body impact of the normal law with exponent
// force_exponent (its `exponent`; Hertz's 1.5 unless given), solved numerically.
double alpha_for_restitution(double restitution, NormalTension tension,
                             double force_exponent = 1.5);
// Restitution of a two-body impact with Tsuji constant alpha.
double restitution_for_alpha(double alpha, NormalTension tension, double force_exponent = 1.5);

}  // namespace granudamp
