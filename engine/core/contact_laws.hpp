#pragma once
// The registered contact laws (kernels/laws/), and the one place a law is
// chosen: every stage that needs the law (the pair, wall and membrane
// forces, the energy, the servo's stiffness, the stability monitor, the time
// step) runs `with_law(materials.law(), ...)` and is compiled once per law.
// A new law is its header plus a line here and its material keys in
// io/scene.cpp (docs/architecture.md, "Adding a contact law").

#include "engine/core/registry.hpp"
#include "kernels/laws/hertz_mindlin.hpp"
#include "kernels/laws/linear_spring.hpp"

#include <cstdint>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace crumble {

// MaterialDef::law indexes this list; the first is the default.
using ContactLaws = std::tuple<HertzMindlin, LinearSpring>;

template <class Law> constexpr std::uint32_t law_index() {
    return entry_index<ContactLaws, Law>();
}

// body.template operator()<Law>() for the law with this index.
template <class Body> decltype(auto) with_law(std::uint32_t law, Body&& body) {
    return with_entry<ContactLaws>(law, std::forward<Body>(body));
}

// The laws' scene names, in index order.
inline std::vector<std::string> contact_law_names() {
    return entry_names<ContactLaws>();
}

} // namespace crumble
