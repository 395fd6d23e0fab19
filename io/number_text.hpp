#pragma once
// Numbers as text, fast and exact: the shortest decimal that reads back to
// the same double (std::to_chars), for CSV and VTK exports of big frames.

#include <charconv>
#include <cstdint>
#include <string>

namespace crumble {

inline void put_number(std::string& out, double v) {
    char buf[32];
    out.append(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

inline void put_number(std::string& out, std::uint64_t v) {
    char buf[24];
    out.append(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

} // namespace crumble
