#pragma once
// A one-line progress bar with rate and time left, on stderr when stderr is
// a terminal; silent otherwise (logs and CI stay clean).

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <unistd.h>

namespace crumble {

class ProgressBar {
public:
    // `total` units of progress (steps, or a protocol's stages).
    explicit ProgressBar(std::uint64_t total)
        : total_(total), enabled_(isatty(STDERR_FILENO)), start_(std::chrono::steady_clock::now()),
          last_(start_) {}

    // `done` of the total units; `particle_steps` of work so far, for the rate.
    void update(std::uint64_t done, double particle_steps) {
        if (!enabled_)
            return;
        const auto now = std::chrono::steady_clock::now();
        if (done < total_ && now - last_ < std::chrono::milliseconds(200))
            return;
        last_ = now;
        const double elapsed = std::chrono::duration<double>(now - start_).count();
        const double fraction =
            total_ ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
        const double rate = elapsed > 0 ? particle_steps / elapsed : 0.0;
        const double left = fraction > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
        const int width = 30, filled = static_cast<int>(fraction * width);
        std::fprintf(stderr, "\r[%.*s%*s] %5.1f%%  %.3g particle-steps/s  %d:%02d left ", filled,
                     "##############################", width - filled, "", 100.0 * fraction, rate,
                     static_cast<int>(left) / 60, static_cast<int>(left) % 60);
        if (done >= total_)
            std::fputc('\n', stderr);
    }

private:
    std::uint64_t total_;
    bool enabled_;
    std::chrono::steady_clock::time_point start_, last_;
};

} // namespace crumble
