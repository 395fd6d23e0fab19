#include "apps/build_info.hpp"

#include "build_commit.hpp" // generated at build time: CRUMBLE_COMMIT

#include <xsimd/xsimd.hpp>

namespace crumble {

nlohmann::json build_info() {
    return {{"version", CRUMBLE_VERSION},
            {"commit", CRUMBLE_COMMIT},
            {"build_type", CRUMBLE_BUILD_TYPE},
            {"instruction_set", xsimd::default_arch::name()}};
}

std::string version_line() {
    const auto b = build_info();
    return "crumble " + b["version"].get<std::string>() + " (commit " +
           b["commit"].get<std::string>() + ", " + b["build_type"].get<std::string>() + ", " +
           b["instruction_set"].get<std::string>() + ")";
}

} // namespace crumble
