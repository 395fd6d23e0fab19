#pragma once
// A line chart as SVG: axes with ticks at round numbers, one polyline per
// series, a legend. Enough for the paper's figures; nothing more.

#include <string>
#include <vector>

namespace crumble {

struct ChartSeries {
    std::string label;
    std::vector<double> x, y;
    bool markers = false; // a dot at each point too (a one-point series shows)
};

struct Chart {
    std::string title, x_label, y_label;
    std::vector<ChartSeries> series;
    int width = 720, height = 480;
    // A fixed x range (points outside are left out); lo >= hi means "fit the data".
    double x_lo = 0.0, x_hi = 0.0;
};

std::string chart_svg(const Chart& chart);

// Tick positions at 1, 2 or 5 times a power of ten covering [lo, hi].
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

} // namespace crumble
