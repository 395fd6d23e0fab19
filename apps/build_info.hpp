#pragma once
// What this binary is: version, commit, build type and the SIMD instruction
// set it was compiled for. Printed by --version, recorded in every summary.

#include <nlohmann/json.hpp>

#include <string>

namespace crumble {

std::string version_line();
nlohmann::json build_info();

} // namespace crumble
