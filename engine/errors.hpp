#pragma once
#include <stdexcept>
#include <string>

namespace crumble {

// Bad input: a scene, a file or an option the engine refuses to run. The
// message is complete (it names the key or particle, the line where known,
// and the reason) and is printed as is by the command-line tool.
struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

} // namespace crumble
