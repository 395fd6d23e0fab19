#pragma once
// The registered contact laws (kernels/laws/), and the one place a law is
// chosen: every stage that needs the law (the pair, wall and membrane
// forces, the energy, the servo's stiffness, the stability monitor, the time
// step) runs `with_law(materials.law(), ...)` and is compiled once per law.
// A new law is its header plus a line here and its material keys in
// io/scene.cpp (docs/architecture.md, "Adding a contact law").

#include "kernels/laws/hertz_mindlin.hpp"
#include "kernels/laws/linear_spring.hpp"

#include <cstdint>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

namespace crumble {

// MaterialDef::law indexes this list; the first is the default.
using ContactLaws = std::tuple<HertzMindlin, LinearSpring>;
constexpr std::uint32_t contact_law_count = std::tuple_size_v<ContactLaws>;

// The index of Law in ContactLaws.
template <class Law> constexpr std::uint32_t law_index() {
    return []<std::size_t... k>(std::index_sequence<k...>) {
        std::uint32_t index = 0;
        ((std::is_same_v<Law, std::tuple_element_t<k, ContactLaws>> ? (index = k, 0) : 0), ...);
        return index;
    }
    (std::make_index_sequence<contact_law_count>{});
}

// body.template operator()<Law>() for the law with this index.
template <class Body> decltype(auto) with_law(std::uint32_t law, Body&& body) {
    return [&]<std::size_t... k>(std::index_sequence<k...>)->decltype(auto) {
        using Result = decltype(body.template operator()<std::tuple_element_t<0, ContactLaws>>());
        if constexpr (std::is_void_v<Result>) {
            ((law == k ? (body.template operator()<std::tuple_element_t<k, ContactLaws>>(), 0) : 0),
             ...);
        } else {
            Result r{};
            ((law == k ? (r = body.template operator()<std::tuple_element_t<k, ContactLaws>>(), 0)
                       : 0),
             ...);
            return r;
        }
    }
    (std::make_index_sequence<contact_law_count>{});
}

// The laws' scene names, in index order.
inline std::vector<std::string> contact_law_names() {
    std::vector<std::string> names;
    for (std::uint32_t k = 0; k < contact_law_count; ++k)
        with_law(k, [&]<class Law>() { names.push_back(Law::name); });
    return names;
}

} // namespace crumble
