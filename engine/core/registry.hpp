#pragma once
// A compile-time list of alternatives (the contact laws, the breakage
// criteria), and the one switch that picks one by its index: the scene
// names it, the stages are compiled once for each.

#include <cstddef>
#include <cstdint>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

namespace crumble {

// body.template operator()<E>() for the entry E of the tuple List at index.
template <class List, class Body> decltype(auto) with_entry(std::size_t index, Body&& body) {
    return [&]<std::size_t... k>(std::index_sequence<k...>)->decltype(auto) {
        using Result = decltype(body.template operator()<std::tuple_element_t<0, List>>());
        if constexpr (std::is_void_v<Result>) {
            ((index == k ? (body.template operator()<std::tuple_element_t<k, List>>(), 0) : 0),
             ...);
        } else {
            Result r{};
            ((index == k ? (r = body.template operator()<std::tuple_element_t<k, List>>(), 0) : 0),
             ...);
            return r;
        }
    }
    (std::make_index_sequence<std::tuple_size_v<List>>{});
}

// The index of E in List.
template <class List, class E> constexpr std::uint32_t entry_index() {
    return []<std::size_t... k>(std::index_sequence<k...>) {
        std::uint32_t index = 0;
        ((std::is_same_v<E, std::tuple_element_t<k, List>> ? (index = k, 0) : 0), ...);
        return index;
    }
    (std::make_index_sequence<std::tuple_size_v<List>>{});
}

// The entries' `name`s, in index order (the scene's words for them).
template <class List> std::vector<std::string> entry_names() {
    return []<std::size_t... k>(std::index_sequence<k...>) {
        return std::vector<std::string>{std::tuple_element_t<k, List>::name...};
    }
    (std::make_index_sequence<std::tuple_size_v<List>>{});
}

} // namespace crumble
