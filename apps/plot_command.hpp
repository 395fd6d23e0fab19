#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace crumble {

struct PlotOptions {
    // Run directories with a triaxial series.csv, or one sweep directory.
    std::vector<std::filesystem::path> runs;
    std::vector<std::string> labels; // one per run; default the directory name
    std::filesystem::path output;    // directory for the charts (a sweep's: DIR/charts)
    std::vector<std::string> columns; // --y: more charts, these columns against axial strain
    bool png = false;                 // also PNG, through rsvg-convert
};

// `crumble plot`: the paper's figures from triaxial series, or from a
// sweep's bands (a mean line and a min-max band per group). Returns the
// exit status.
int plot_command(const PlotOptions& options);

} // namespace crumble
