#include "apps/plot_command.hpp"

#include "engine/errors.hpp"
#include "io/run_outputs.hpp"
#include "io/svg_chart.hpp"

#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

namespace crumble {

namespace {

using Columns = std::map<std::string, std::vector<double>>;

Columns read_series(const std::filesystem::path& run) {
    const std::filesystem::path path = run / "series.csv";
    std::ifstream in(path);
    if (!in)
        throw InputError(path.string() + ": cannot open (is " + run.string() +
                         " a run directory?)");
    std::string line;
    std::getline(in, line);
    std::vector<std::string> names;
    std::stringstream header(line);
    for (std::string n; std::getline(header, n, ',');)
        names.push_back(n);
    Columns c;
    std::size_t row = 1;
    while (std::getline(in, line)) {
        ++row;
        std::stringstream cells(line);
        std::size_t k = 0;
        for (std::string v; std::getline(cells, v, ','); ++k) {
            if (k >= names.size())
                throw InputError(path.string() + ":" + std::to_string(row) +
                                 ": more values than columns");
            c[names[k]].push_back(std::strtod(v.c_str(), nullptr));
        }
    }
    for (const char* need : {"axial_strain", "deviatoric_stress", "volumetric_strain"})
        if (!c.count(need))
            throw InputError(path.string() + ": no '" + need + "' column: not a triaxial series");
    return c;
}

struct Figure {
    const char* file;
    const char* title;
    const char* x_column;
    double x_scale;
    const char* x_label;
    const char* y_column;
    double y_scale;
    const char* y_label;
    double x_lo = 0.0, x_hi = 0.0; // a fixed x range, or fit the data
};

// The paper's figures (de Bono & McDowell): 2/5/6, 7, 8, 10, 11.
const Figure figures[] = {
    {"deviatoric-stress", "Deviatoric stress", "axial_strain", 100, "axial strain (%)",
     "deviatoric_stress", 1e-6, "q (MPa)"},
    {"volumetric-strain", "Volumetric strain (contraction positive)", "axial_strain", 100,
     "axial strain (%)", "volumetric_strain", 100, "volumetric strain (%)"},
    {"stress-dilatancy", "Stress-dilatancy", "dilatancy", 1,
     "dilatancy d(eps_v)/d(eps_s) (contraction positive)", "stress_ratio", 1, "q/p'", -1.5, 1.5},
    {"stress-ratio", "Stress ratio", "axial_strain", 100, "axial strain (%)", "stress_ratio", 1,
     "q/p'"},
    {"particles", "Number of particles", "axial_strain", 100, "axial strain (%)", "particles", 1,
     "particles"},
    {"surface-area", "Total surface area", "axial_strain", 100, "axial strain (%)", "surface_area",
     1e4, "surface area (cm^2)"},
    {"void-ratio", "Void ratio", "axial_strain", 100, "axial strain (%)", "void_ratio", 1, "e"},
};

} // namespace

int plot_command(const PlotOptions& o) {
    if (!o.labels.empty() && o.labels.size() != o.runs.size())
        throw InputError("plot: give one --label per run (" + std::to_string(o.runs.size()) +
                         " runs, " + std::to_string(o.labels.size()) + " labels)");
    std::vector<Columns> runs;
    for (const auto& r : o.runs)
        runs.push_back(read_series(r));
    if (o.png && std::system("command -v rsvg-convert > /dev/null 2>&1") != 0)
        throw InputError("plot --png needs rsvg-convert (Debian package librsvg2-bin)");
    std::filesystem::create_directories(o.output);

    for (const Figure& f : figures) {
        Chart chart;
        chart.title = f.title;
        chart.x_label = f.x_label;
        chart.y_label = f.y_label;
        chart.x_lo = f.x_lo;
        chart.x_hi = f.x_hi;
        for (std::size_t k = 0; k < runs.size(); ++k) {
            const Columns& c = runs[k];
            if (!c.count(f.x_column) || !c.count(f.y_column))
                continue;
            ChartSeries s;
            s.label = o.labels.empty() ? o.runs[k].filename().string() : o.labels[k];
            if (s.label.empty())
                s.label = o.runs[k].parent_path().filename().string();
            for (double v : c.at(f.x_column))
                s.x.push_back(v * f.x_scale);
            for (double v : c.at(f.y_column))
                s.y.push_back(v * f.y_scale);
            chart.series.push_back(std::move(s));
        }
        const std::filesystem::path svg = o.output / (std::string(f.file) + ".svg");
        write_atomically(svg, [&](std::ostream& out) { out << chart_svg(chart); });
        if (o.png) {
            const std::filesystem::path png = o.output / (std::string(f.file) + ".png");
            const std::string partial = png.string() + ".partial";
            const std::string command =
                "rsvg-convert -f png -o '" + partial + "' '" + svg.string() + "'";
            if (std::system(command.c_str()) != 0)
                throw std::runtime_error("rsvg-convert failed on " + svg.string());
            std::filesystem::rename(partial, png);
        }
    }
    return 0;
}

} // namespace crumble
