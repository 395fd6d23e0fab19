// libFuzzer target for the trajectory reader: any bytes either read as a
// trajectory or are refused with InputError; nothing else may happen (no
// crash, no sanitizer report, no other exception).

#include "engine/core/errors.hpp"
#include "io/trajectory.hpp"

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include <unistd.h>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::string path = "/tmp/crumble_fuzz_" + std::to_string(::getpid()) + ".crumble";
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    try {
        crumble::TrajectoryReader r(path, {std::uint64_t{64} << 20});
        for (std::size_t k = 0; k < r.frames(); ++k)
            r.frame(k);
        r.events();
    } catch (const crumble::InputError&) {
    }
    return 0;
}
