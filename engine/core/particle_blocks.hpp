#pragma once
// The split of the particles among the worker threads that every
// per-particle stage of a step shares (pairs go with their first particle).
// Block b runs on thread slot b whenever that slot is free, so a particle's
// columns stay in one core's cache from stage to stage and from step to step.
// This matters here: on the 2-core machine a cache line written by one core
// and read by the other costs about 200 ns (415 ns measured for a round
// trip), and with TBB's own partitioners, which deal ranges out relative to
// whichever thread starts the loop, the pair kernel ran 1.7x slower per
// thread at 2 threads than at 1.
//
// Fixed blocks give up the partitioners' load balance, so the blocks
// balance themselves: each block's time in the stages is measured, and
// every few steps the bounds move towards equal times. A particle's
// results do not depend on the block it is in, so the bounds never change
// a trajectory's bits.
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <type_traits>
#include <vector>

namespace crumble {

// The blocks' running maximum: `seen` becomes at least m.
inline void raise_to(std::atomic<double>& seen, double m) {
    double now = seen.load();
    while (m > now && !seen.compare_exchange_weak(now, m)) {
    }
}

// A block's place among a loop's blocks, for work a stage deals out by
// block rather than by particle (the membrane's nodes, Membrane::MeshShare):
// block b of every loop runs on thread slot b whenever that slot is free, so
// a share's data stays with one core from loop to loop.
struct BlockShare {
    std::size_t index = 0, count = 1;
};

class ParticleBlocks {
public:
    // Splits particles 0 ... n-1 into one block per thread of the current
    // parallelism, of about equal cost: a particle counts 1 plus its pairs
    // (`pair_offset`, size n+1, as the pair list's; null counts 1 each),
    // weighted by the time a count took in its block since the last split.
    void split(std::size_t n, const std::uint32_t* pair_offset);
    // Once a step: every `balance_every` steps, moves the bounds halfway
    // towards equal measured times.
    void end_step();

    // body(first, last) or body(first, last, share) once for each block, in
    // parallel. The blocks of the last split are used (and timed) while they
    // cover n particles at the same parallelism; otherwise n is split evenly
    // for this call.
    template <class Body> void for_each(std::size_t n, const Body& body) const {
        if (covers(n)) {
            run(bounds_, body, seconds_.get());
        } else {
            ParticleBlocks even;
            even.split(n, nullptr);
            run(even.bounds_, body, nullptr);
        }
    }

    std::size_t count() const { return bounds_.empty() ? 0 : bounds_.size() - 1; }

    static constexpr std::uint64_t balance_every = 16;

private:
    // A block's time, on a cache line of its own (each is written by its core).
    struct alignas(64) Seconds {
        double value = 0.0;
    };

    bool covers(std::size_t n) const;
    double work(std::size_t i) const { return static_cast<double>(i) + work_[i]; }
    // Bounds of equal cost, each block's work weighted by its measured rate.
    std::vector<std::size_t> equal_cost_bounds(std::size_t n) const;

    template <class Body>
    static void run(const std::vector<std::size_t>& bounds, const Body& body, Seconds* seconds) {
        const std::size_t blocks = bounds.size() - 1;
        const auto call = [&](std::size_t b) {
            if constexpr (std::is_invocable_v<const Body&, std::size_t, std::size_t, BlockShare>)
                body(bounds[b], bounds[b + 1], BlockShare{b, blocks});
            else
                body(bounds[b], bounds[b + 1]);
        };
        if (blocks == 1) {
            call(0);
            return;
        }
        run_blocks(blocks, [&](std::size_t b) {
            const auto start = std::chrono::steady_clock::now();
            call(b);
            if (seconds)
                seconds[b].value +=
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        });
    }
    // One task per block; a task takes the block of its thread slot if no
    // other task has, else the first one left, so every block runs once
    // whichever threads the tasks land on.
    template <class Task> static void run_blocks(std::size_t blocks, const Task& task) {
        const auto taken = std::make_unique<std::atomic<bool>[]>(blocks);
        const auto claim = [&](std::size_t b) { return !taken[b].exchange(true); };
        tbb::parallel_for(
            std::size_t{0}, blocks,
            [&](std::size_t) {
                const int slot = tbb::this_task_arena::current_thread_index();
                std::size_t b = slot >= 0 ? std::size_t(slot) : blocks;
                if (b >= blocks || !claim(b))
                    for (b = 0; !claim(b); ++b) {
                    }
                task(b);
            },
            tbb::simple_partitioner{});
    }

    std::vector<std::size_t> bounds_;    // block b is particles bounds_[b] ... bounds_[b+1]-1
    std::vector<double> work_;           // the pairs before particle i (n+1 entries)
    std::vector<double> rate_;           // seconds per unit of work, per block, last measured
    std::unique_ptr<Seconds[]> seconds_; // since the last balance
    std::uint64_t steps_ = 0;            // since the last balance
};

} // namespace crumble
