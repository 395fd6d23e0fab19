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
    ProgressBar(std::uint64_t total_steps, std::size_t particles)
        : total_(total_steps), particles_(particles), enabled_(isatty(STDERR_FILENO)),
          start_(std::chrono::steady_clock::now()), last_(start_) {}

    void update(std::uint64_t step) {
        if (!enabled_)
            return;
        const auto now = std::chrono::steady_clock::now();
        if (step < total_ && now - last_ < std::chrono::milliseconds(200))
            return;
        last_ = now;
        const double elapsed = std::chrono::duration<double>(now - start_).count();
        const double fraction = total_ ? static_cast<double>(step) / static_cast<double>(total_) : 1.0;
        const double rate = elapsed > 0 ? static_cast<double>(step) * static_cast<double>(particles_) / elapsed : 0.0;
        const double left = fraction > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
        const int width = 30, filled = static_cast<int>(fraction * width);
        std::fprintf(stderr, "\r[%.*s%*s] %5.1f%%  %.3g particle-steps/s  %d:%02d left ", filled,
                     "##############################", width - filled, "", 100.0 * fraction, rate,
                     static_cast<int>(left) / 60, static_cast<int>(left) % 60);
        if (step >= total_)
            std::fputc('\n', stderr);
    }

private:
    std::uint64_t total_;
    std::size_t particles_;
    bool enabled_;
    std::chrono::steady_clock::time_point start_, last_;
};

} // namespace crumble
