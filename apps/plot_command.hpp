#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace crumble {

struct PlotOptions {
    std::vector<std::filesystem::path> runs; // run directories with a triaxial series.csv
    std::vector<std::string> labels;         // one per run; default the directory name
    std::filesystem::path output;            // directory for the charts
    bool png = false;                        // also PNG, through rsvg-convert
};

// `crumble plot`: the paper's figures from triaxial series. Returns the exit status.
int plot_command(const PlotOptions& options);

} // namespace crumble
