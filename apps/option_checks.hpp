#pragma once
// Checks of command-line values whose refusals read as one line in the
// option's own terms: `--threads: must be a positive integer, got 0`.
// (CLI11's own ranges print their bounds with std::to_string: 300 digits
// for the largest double.)

#include <CLI/CLI.hpp>

#include <cstdio>
#include <functional>
#include <string>

namespace crumble {

// A check of a number that must parse whole (as an integer when `integer`)
// and satisfy `ok`; otherwise "must be WHAT, got TEXT". `shown` is what the
// help gives beside the type.
inline CLI::Validator number_check(std::string what, std::string shown, bool integer,
                                   std::function<bool(double)> ok) {
    return CLI::Validator(
        [what, integer, ok](const std::string& text) {
            std::size_t used = 0;
            double v = 0.0;
            try {
                v = integer ? static_cast<double>(std::stoll(text, &used)) : std::stod(text, &used);
            } catch (const std::exception&) {
                used = 0;
            }
            return used > 0 && used == text.size() && ok(v) ? std::string()
                                                            : "must be " + what + ", got " + text;
        },
        shown);
}

inline CLI::Validator positive_integer() {
    return number_check("a positive integer", "> 0", true, [](double v) { return v > 0; });
}

inline CLI::Validator positive_number() {
    return number_check("a positive number", "> 0", false, [](double v) { return v > 0; });
}

inline CLI::Validator between(double lo, double hi) {
    char what[64], shown[64];
    std::snprintf(what, sizeof what, "a number from %g to %g", lo, hi);
    std::snprintf(shown, sizeof shown, "in [%g, %g]", lo, hi);
    return number_check(what, shown, false, [lo, hi](double v) { return v >= lo && v <= hi; });
}

inline CLI::Validator integer_between(long long lo, long long hi) {
    const std::string range = std::to_string(lo) + " to " + std::to_string(hi);
    return number_check("an integer from " + range, "in [" + range + "]", true,
                        [lo, hi](double v) { return v >= lo && v <= hi; });
}

} // namespace crumble
