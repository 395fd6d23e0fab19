#pragma once
// `crumble bench`: the scene-level benchmark suite (scenes/bench/), and with
// --accuracy the speed-against-accuracy sweep (apps/accuracy_sweep.cpp).

#include <filesystem>
#include <string>
#include <vector>

namespace crumble {

struct BenchOptions {
    std::vector<std::string> scenes; // names under scenes/bench/ or paths; empty: the default set
    std::vector<int> threads;        // empty: 1 and 2
    std::filesystem::path json;      // records, when given
    std::uint64_t warmup = 2000;     // steps before timing
    std::uint64_t steps = 20000;     // timed steps per repeat
    int repeats = 3;                 // the record is their median
    std::vector<std::string> overrides; // --set, for every scene and variant
    // NAME:KEY=VALUE[;KEY=VALUE]...: configurations timed in turn on each
    // scene (ABAB, so that the machine's load falls on all alike).
    std::vector<std::string> variants;
    bool accuracy = false;
    std::filesystem::path output = "bench-accuracy"; // the accuracy charts and records
    bool quick = false;                              // accuracy sweep: fewer points
};

int bench_command(const BenchOptions& options);
int accuracy_command(const BenchOptions& options);

} // namespace crumble
