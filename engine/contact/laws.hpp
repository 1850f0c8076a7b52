#pragma once
// The laws a scene can pick, one list per family (docs/contact-laws.md
// "Writing a law: the linear spring, a worked example").
// The force loop's instantiations are generated from these lists (engine/world.cpp
// `pick_model`), and so are the time step's bound (time_step.cpp) and the energy
// bookkeeping: adding a law is its file and one entry here. Within a list the first law
// whose `chosen` holds for the scene is taken; the last of each list is always chosen.
#include <array>
#include <string_view>
#include <type_traits>
#include <utility>

#include "contact.hpp"

namespace granudamp {

template <class... Laws>
struct LawList {};

using NormalLaws = LawList<Hertz, LinearSpring>;
using DampingLaws = LawList<Damping<true>, Damping<false>, NoDamping>;
using FrictionLaws = LawList<Friction, NoFriction>;
using RollingLaws = LawList<RollingResistance, NoRollingResistance>;

// f.template operator()<Law>() for the law of the list the choice picks.
template <class First, class... Rest, class F>
decltype(auto) with_chosen(LawList<First, Rest...>, const LawChoice& c, F&& f) {
  if constexpr (sizeof...(Rest) == 0) {
    return f.template operator()<First>();
  } else {
    if (First::chosen(c)) return f.template operator()<First>();
    return with_chosen(LawList<Rest...>{}, c, std::forward<F>(f));
  }
}

// The scene words of a list (the schema's enum of contact.normal_law is checked against
// the normal laws' in the suite).
template <class... Laws>
constexpr std::array<std::string_view, sizeof...(Laws)> scene_words(LawList<Laws...>) {
  return {Laws::scene_word...};
}

// The model of a choice of laws, with what cannot matter taken out: rolling resistance
// without spins is off, and spins are integrated only for a law with a torque. So choices
// that compute the same thing share one instantiation.
template <class N, class D, class F, class R, bool kRotation>
using ModelOf = ContactModel<N, D, F, std::conditional_t<kRotation, R, NoRollingResistance>,
                             kRotation && (F::enabled || R::enabled)>;

// f.template operator()<Model>() for the contact model the choice picks.
template <class F>
decltype(auto) with_chosen_model(const LawChoice& c, F&& f) {
  return with_chosen(NormalLaws{}, c, [&]<class N>() -> decltype(auto) {
    return with_chosen(DampingLaws{}, c, [&]<class D>() -> decltype(auto) {
      return with_chosen(FrictionLaws{}, c, [&]<class T>() -> decltype(auto) {
        return with_chosen(RollingLaws{}, c, [&]<class R>() -> decltype(auto) {
          if (c.rotation) return f.template operator()<ModelOf<N, D, T, R, true>>();
          return f.template operator()<ModelOf<N, D, T, R, false>>();
        });
      });
    });
  });
}

}  // namespace granudamp
