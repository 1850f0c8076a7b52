#pragma once
// The scene word `restitution` turned into Tsuji's alpha (docs/contact-laws.md
// "Restitution and alpha"), from the dimensionless impact equation
// x'' = -x^1.5 - alpha x^0.25 x', independent of speed and material.
namespace granudamp {

enum class NormalTension;

// Tsuji alpha giving restitution e in a two-body impact: closed form when tension is
// allowed, solved numerically when the force is clipped.
double alpha_for_restitution(double restitution, NormalTension tension);
// Restitution of a two-body impact with Tsuji constant alpha.
double restitution_for_alpha(double alpha, NormalTension tension);

}  // namespace granudamp
