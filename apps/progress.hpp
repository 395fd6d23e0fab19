#pragma once
// A run's progress on stderr: a one-line bar with rate and time left when
// stderr is a terminal; with `every` seconds set, a plain line at that
// interval instead (batch logs, where a bar's carriage returns are noise);
// silent otherwise, and always when quiet.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>
#include <unistd.h>

namespace crumble {

struct ProgressStyle {
    double every = 0.0;        // > 0: a plain line every `every` seconds
    bool quiet = false;        // nothing at all
    const char* unit = "step"; // what `done` counts, for the plain lines
};

// "0:42", "12:05", "3:02:11".
inline std::string clock_text(double seconds) {
    const auto s = static_cast<long long>(seconds < 0 ? 0 : seconds + 0.5);
    char text[32];
    if (s >= 3600)
        std::snprintf(text, sizeof text, "%lld:%02lld:%02lld", s / 3600, s / 60 % 60, s % 60);
    else
        std::snprintf(text, sizeof text, "%lld:%02lld", s / 60, s % 60);
    return text;
}

class ProgressBar {
public:
    // `total` units of progress (steps, or a protocol's stages).
    explicit ProgressBar(std::uint64_t total, ProgressStyle style = {})
        : total_(total), style_(style), mode_(style.quiet             ? Mode::silent
                                              : style.every > 0       ? Mode::lines
                                              : isatty(STDERR_FILENO) ? Mode::bar
                                                                      : Mode::silent),
          start_(std::chrono::steady_clock::now()), last_(start_) {}

    // `done` of the total units; `particle_steps` of work so far, for the rate.
    void update(std::uint64_t done, double particle_steps) {
        if (mode_ == Mode::silent)
            return;
        const auto now = std::chrono::steady_clock::now();
        if (mode_ == Mode::lines) {
            if (now - last_ < std::chrono::duration<double>(style_.every))
                return;
        } else if (done < total_ && now - last_ < std::chrono::milliseconds(200)) {
            return;
        }
        last_ = now;
        const double elapsed = std::chrono::duration<double>(now - start_).count();
        const double fraction =
            total_ ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
        const double rate = elapsed > 0 ? particle_steps / elapsed : 0.0;
        const double left = fraction > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
        if (mode_ == Mode::lines) {
            const std::string remaining =
                fraction > 0 ? clock_text(left) + " left" : std::string("time left unknown");
            std::fprintf(stderr,
                         "crumble: %s %llu of %llu (%.1f%%), %.3g particle-steps/s, %s elapsed, "
                         "%s\n",
                         style_.unit, static_cast<unsigned long long>(done),
                         static_cast<unsigned long long>(total_), 100.0 * fraction, rate,
                         clock_text(elapsed).c_str(), remaining.c_str());
            std::fflush(stderr);
            return;
        }
        const int width = 30, filled = static_cast<int>(fraction * width);
        std::fprintf(stderr, "\r[%.*s%*s] %5.1f%%  %.3g particle-steps/s  %s left ", filled,
                     "##############################", width - filled, "", 100.0 * fraction, rate,
                     clock_text(left).c_str());
        if (done >= total_)
            std::fputc('\n', stderr);
    }

    // A line that stays (a protocol's stage report), in whatever mode shows progress.
    void note(const std::string& text) const {
        if (mode_ == Mode::bar)
            std::fprintf(stderr, "\r%s\n", text.c_str());
        else if (mode_ == Mode::lines)
            std::fprintf(stderr, "crumble: %s\n", text.c_str());
    }

private:
    enum class Mode { silent, bar, lines };
    std::uint64_t total_;
    ProgressStyle style_;
    Mode mode_;
    std::chrono::steady_clock::time_point start_, last_;
};

} // namespace crumble
