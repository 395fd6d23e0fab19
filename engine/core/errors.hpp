#pragma once
#include <charconv>
#include <stdexcept>
#include <string>

namespace crumble {

// Bad input: a scene, a file or an option the engine refuses to run. The
// message is complete (it names the key or particle, the line where known,
// and the reason) and is printed as is by the command-line tool.
struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// A number in an error message, as %g writes it, not std::to_string's six
// fixed decimals ("-0.000000"): a value read from the input in the shortest
// text that reads back to it ("-0", "0.002", "1e-05"); a computed one to
// `digits` significant digits.
inline std::string number_text(double v, int digits = 0) {
    char text[40];
    const auto end =
        digits > 0 ? std::to_chars(text, text + sizeof text, v, std::chars_format::general, digits)
                   : std::to_chars(text, text + sizeof text, v);
    return std::string(text, end.ptr);
}

} // namespace crumble
