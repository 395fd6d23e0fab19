#pragma once
// A line chart as SVG: axes with ticks at round numbers, one polyline per
// series, optionally a shaded band or error bars, a legend below the axes
// (so it never covers a curve). Enough for the paper's figures.

#include <filesystem>
#include <string>
#include <vector>

namespace crumble {

struct ChartSeries {
    std::string label;
    std::vector<double> x, y;
    bool markers = false; // a dot at each point too (a one-point series shows)
    // A spread about y at each point (an ensemble's minimum and maximum): a
    // shaded band, or with markers an error bar at each point. Empty: none.
    std::vector<double> lo{}, hi{};
};

struct Chart {
    std::string title, x_label, y_label;
    std::vector<ChartSeries> series;
    int width = 720, height = 480;
    // A fixed x range (points outside are left out); lo >= hi means "fit the data".
    double x_lo = 0.0, x_hi = 0.0;
};

std::string chart_svg(const Chart& chart);

// rsvg-convert (Debian librsvg2-bin) on PATH.
bool svg_to_png_available();
// `svg` drawn into `png` by rsvg-convert, run with an argument vector (no
// shell, so any path is safe), written under "<png>.partial" and renamed.
// std::runtime_error when it fails.
void svg_to_png(const std::filesystem::path& svg, const std::filesystem::path& png);

// Tick positions at 1, 2 or 5 times a power of ten covering [lo, hi].
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

} // namespace crumble
