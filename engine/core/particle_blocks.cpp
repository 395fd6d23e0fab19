#include "engine/core/particle_blocks.hpp"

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

std::vector<std::size_t> ParticleBlocks::equal_cost_bounds(std::size_t n) const {
    const std::size_t blocks = std::max<std::size_t>(1, std::min(threads(), n));
    // The rate of the block that held particle i at the last measurement
    // (the old bounds, cut to n); 1 where nothing was measured.
    const bool measured = rate_.size() == count() && count() == blocks;
    std::vector<double> cost(n + 1, 0.0);
    std::size_t b = 0;
    for (std::size_t i = 0; i < n; ++i) {
        while (measured && b + 1 < blocks && i >= bounds_[b + 1])
            ++b;
        const double rate = measured ? rate_[b] : 1.0;
        cost[i + 1] = cost[i] + rate * (work(i + 1) - work(i));
    }
    std::vector<std::size_t> bounds(blocks + 1, n);
    bounds[0] = 0;
    std::size_t i = 0;
    for (std::size_t k = 1; k < blocks; ++k) {
        const double target = cost[n] * static_cast<double>(k) / static_cast<double>(blocks);
        while (i < n && cost[i] < target)
            ++i;
        bounds[k] = i;
    }
    return bounds;
}

void ParticleBlocks::split(std::size_t n, const std::uint32_t* pair_offset) {
    work_.assign(n + 1, 0.0);
    if (pair_offset)
        for (std::size_t i = 0; i <= n; ++i)
            work_[i] = pair_offset[i];
    bounds_ = equal_cost_bounds(n);
    seconds_ = std::make_unique<Seconds[]>(count());
    steps_ = 0;
}

void ParticleBlocks::end_step() {
    if (count() < 2 || ++steps_ < balance_every)
        return;
    const std::size_t n = bounds_.back();
    rate_.assign(count(), 1.0);
    bool timed = true;
    for (std::size_t b = 0; b < count(); ++b) {
        const double w = work(bounds_[b + 1]) - work(bounds_[b]);
        timed = timed && seconds_[b].value > 0.0 && w > 0.0;
        if (w > 0.0 && seconds_[b].value > 0.0)
            rate_[b] = seconds_[b].value / w;
    }
    if (timed) {
        // Halfway: a bound moved all the way would follow the noise of
        // one interval's timing.
        const std::vector<std::size_t> target = equal_cost_bounds(n);
        for (std::size_t b = 1; b < count(); ++b)
            bounds_[b] = (bounds_[b] + target[b]) / 2;
    }
    for (std::size_t b = 0; b < count(); ++b)
        seconds_[b].value = 0.0;
    steps_ = 0;
}

bool ParticleBlocks::covers(std::size_t n) const {
    return !bounds_.empty() && bounds_.back() == n &&
           count() == std::min(threads(), std::max<std::size_t>(n, 1));
}

} // namespace crumble
