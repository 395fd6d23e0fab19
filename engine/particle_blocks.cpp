#include "engine/particle_blocks.hpp"

#include <tbb/global_control.h>

#include <algorithm>

namespace crumble {

namespace {

std::size_t threads() {
    const auto allowed =
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
    const auto arena = std::size_t(tbb::this_task_arena::max_concurrency());
    return std::max<std::size_t>(1, std::min(allowed, arena));
}

} // namespace

void ParticleBlocks::split(std::size_t n, const std::uint32_t* pair_offset) {
    const std::size_t blocks = std::max<std::size_t>(1, std::min(threads(), n));
    const auto work = [&](std::size_t i) -> double {
        return double(i) + (pair_offset ? double(pair_offset[i]) : 0.0);
    };
    bounds_.assign(blocks + 1, n);
    bounds_[0] = 0;
    const double total = work(n);
    std::size_t i = 0;
    for (std::size_t b = 1; b < blocks; ++b) {
        const double target = total * double(b) / double(blocks);
        while (i < n && work(i) < target)
            ++i;
        bounds_[b] = i;
    }
}

bool ParticleBlocks::covers(std::size_t n) const {
    return !bounds_.empty() && bounds_.back() == n &&
           count() == std::min(threads(), std::max<std::size_t>(n, 1));
}

} // namespace crumble
