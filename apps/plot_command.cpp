#include "apps/plot_command.hpp"

#include "apps/sweep.hpp"
#include "engine/core/errors.hpp"
#include "io/run_outputs.hpp"
#include "io/series_table.hpp"
#include "io/svg_chart.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace crumble {

namespace {

namespace fs = std::filesystem;

SeriesTable read_triaxial_series(const fs::path& run) {
    const fs::path path = run / "series.csv";
    if (!series_table_exists(path))
        throw InputError(path.string() + ": cannot open (is " + run.string() +
                         " a run directory?)");
    SeriesTable t = read_series_table(path);
    for (const char* need : {"axial_strain", "deviatoric_stress", "volumetric_strain"})
        if (!t.has(need))
            throw InputError(path.string() + ": no '" + need + "' column: not a triaxial series");
    return t;
}

struct Figure {
    std::string file;
    std::string title;
    std::string x_column;
    double x_scale;
    std::string x_label;
    std::string y_column;
    double y_scale;
    std::string y_label;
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

// The paper's figures, then one per --y column against axial strain.
std::vector<Figure> figures_to_draw(const PlotOptions& o) {
    std::vector<Figure> all(std::begin(figures), std::end(figures));
    for (const std::string& c : o.columns)
        all.push_back({"column-" + c, c, "axial_strain", 100, "axial strain (%)", c, 1, c});
    return all;
}

void write_chart(const Chart& chart, const fs::path& dir, const std::string& file, bool png) {
    const fs::path svg = dir / (file + ".svg");
    write_atomically(svg, [&](std::ostream& out) { out << chart_svg(chart); });
    if (png)
        svg_to_png(svg, dir / (file + ".png"));
}

Chart chart_for(const Figure& f) {
    Chart chart;
    chart.title = f.title;
    chart.x_label = f.x_label;
    chart.y_label = f.y_label;
    chart.x_lo = f.x_lo;
    chart.x_hi = f.x_hi;
    return chart;
}

void check_columns(const PlotOptions& o, const std::vector<const SeriesTable*>& tables,
                   const std::string& suffix, const fs::path& where) {
    for (const std::string& c : o.columns)
        if (std::none_of(tables.begin(), tables.end(),
                         [&](const SeriesTable* t) { return t->has(c + suffix); }))
            throw InputError("plot --y " + c + ": no such series column in " + where.string());
}

// The charts of a sweep: per group a mean line and its min-max band from
// bands/<group>.csv, and, when the confining pressure varies, the paper's
// Fig. 9 (breakages and originals broken at 10 % axial strain against it).
int plot_sweep(const PlotOptions& o) {
    const fs::path dir = o.runs.front();
    const auto sweep = read_sweep_file(dir);
    std::vector<std::string> groups;
    std::map<std::string, std::map<std::string, std::string>> values; // group -> key -> value
    for (const auto& r : sweep["realisations"]) {
        const std::string g = r["group"];
        if (std::find(groups.begin(), groups.end(), g) == groups.end())
            groups.push_back(g);
        for (const auto& [key, value] : r["values"].items())
            if (key != "run.seed")
                values[g][key] = value.get<std::string>();
    }
    std::vector<std::string> banded;
    std::map<std::string, SeriesTable> bands;
    for (const std::string& g : groups) {
        const fs::path path = dir / "bands" / (g + ".csv");
        std::error_code ec;
        if (!fs::exists(path, ec))
            continue;
        SeriesTable t = read_series_table(path);
        if (!t.has("axial_strain"))
            continue;
        banded.push_back(g);
        bands.emplace(g, std::move(t));
    }
    if (banded.empty())
        throw InputError("plot: the sweep in " + dir.string() +
                         " has no triaxial bands (bands/*.csv with axial_strain; run crumble "
                         "sweep collect " +
                         dir.string() + " once realisations have completed)");
    std::vector<const SeriesTable*> all;
    for (const auto& [g, t] : bands)
        all.push_back(&t);
    check_columns(o, all, "_mean", dir / "bands");
    if (o.png && !svg_to_png_available())
        throw InputError("plot --png needs rsvg-convert (Debian package librsvg2-bin)");
    const fs::path out = o.output.empty() ? dir / "charts" : o.output;
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec)
        throw InputError(out.string() + ": cannot create the chart directory: " + ec.message());

    for (const Figure& f : figures_to_draw(o)) {
        Chart chart = chart_for(f);
        // Stress against dilatancy pairs two means; a band of either alone
        // would say nothing, so that chart has the mean curve only.
        const bool parametric = f.x_column != "axial_strain";
        for (const std::string& g : banded) {
            const SeriesTable& t = bands.at(g);
            const std::string y = f.y_column + "_mean";
            const std::string x = parametric ? f.x_column + "_mean" : f.x_column;
            if (!t.has(x) || !t.has(y))
                continue;
            ChartSeries s;
            s.label = g;
            for (double v : t.column(x))
                s.x.push_back(v * f.x_scale);
            for (double v : t.column(y))
                s.y.push_back(v * f.y_scale);
            if (!parametric)
                for (const char* edge : {"_min", "_max"})
                    for (double v : t.column(f.y_column + edge))
                        (edge[2] == 'i' ? s.lo : s.hi).push_back(v * f.y_scale);
            chart.series.push_back(std::move(s));
        }
        chart.title += " (mean, min-max shaded)";
        write_chart(chart, out, f.file, o.png);
    }

    // Fig. 9: one set of points per combination of the other varied keys.
    const std::string pressure = "triaxial.confining_pressure";
    const bool varies = std::any_of(banded.begin(), banded.end(), [&](const std::string& g) {
        return values[g].count(pressure);
    });
    if (varies) {
        Chart chart;
        chart.title = "Breakage at 10 % axial strain (mean, min-max bars)";
        chart.x_label = "confining pressure (MPa)";
        chart.y_label = "count";
        std::map<std::string, std::size_t> series_of; // other keys' values -> first series
        for (const std::string& g : banded) {
            std::string others;
            for (const auto& [key, value] : values[g])
                if (key != pressure)
                    others += (others.empty() ? "" : ",") + key + "=" + value;
            if (!series_of.count(others)) {
                series_of[others] = chart.series.size();
                const std::string suffix = others.empty() ? "" : " (" + others + ")";
                for (const char* what : {"breakages", "originals broken"})
                    chart.series.push_back({what + suffix, {}, {}, true, {}, {}});
            }
            const SeriesTable& t = bands.at(g);
            const double tol = 1e-9 * 0.2;
            const double sigma3 = std::strtod(values[g][pressure].c_str(), nullptr) * 1e-6;
            const char* columns[] = {"breakages", "originals_broken"};
            for (int k = 0; k < 2; ++k) {
                ChartSeries& s = chart.series[series_of[others] + static_cast<std::size_t>(k)];
                const std::string c = columns[k];
                if (!t.has(c + "_mean"))
                    continue;
                s.x.push_back(sigma3);
                s.y.push_back(value_at(t, "axial_strain", c + "_mean", 0.1, tol));
                s.lo.push_back(value_at(t, "axial_strain", c + "_min", 0.1, tol));
                s.hi.push_back(value_at(t, "axial_strain", c + "_max", 0.1, tol));
            }
        }
        for (ChartSeries& s : chart.series) {
            // Points in order of pressure, whatever the order of --vary.
            std::vector<std::size_t> order(s.x.size());
            for (std::size_t k = 0; k < order.size(); ++k)
                order[k] = k;
            std::sort(order.begin(), order.end(),
                      [&](std::size_t a, std::size_t b) { return s.x[a] < s.x[b]; });
            ChartSeries sorted{s.label, {}, {}, true, {}, {}};
            for (std::size_t k : order) {
                sorted.x.push_back(s.x[k]);
                sorted.y.push_back(s.y[k]);
                sorted.lo.push_back(s.lo[k]);
                sorted.hi.push_back(s.hi[k]);
            }
            s = std::move(sorted);
        }
        write_chart(chart, out, "breakage-at-10pct", o.png);
    }
    return 0;
}

} // namespace

int plot_command(const PlotOptions& o) {
    if (o.runs.size() == 1 && is_sweep_dir(o.runs.front())) {
        if (!o.labels.empty())
            throw InputError("plot: --label is for run directories; a sweep's groups label its "
                             "charts");
        return plot_sweep(o);
    }
    if (o.output.empty())
        throw InputError("plot: give -o DIR for the charts of run directories");
    if (!o.labels.empty() && o.labels.size() != o.runs.size())
        throw InputError("plot: give one --label per run (" + std::to_string(o.runs.size()) +
                         " runs, " + std::to_string(o.labels.size()) + " labels)");
    std::vector<SeriesTable> runs;
    for (const auto& r : o.runs)
        runs.push_back(read_triaxial_series(r));
    std::vector<const SeriesTable*> all;
    for (const SeriesTable& t : runs)
        all.push_back(&t);
    check_columns(o, all, "", o.runs.front());
    if (o.png && !svg_to_png_available())
        throw InputError("plot --png needs rsvg-convert (Debian package librsvg2-bin)");
    std::error_code ec;
    fs::create_directories(o.output, ec);
    if (ec)
        throw InputError(o.output.string() +
                         ": cannot create the chart directory: " + ec.message());

    for (const Figure& f : figures_to_draw(o)) {
        Chart chart = chart_for(f);
        for (std::size_t k = 0; k < runs.size(); ++k) {
            const SeriesTable& t = runs[k];
            if (!t.has(f.x_column) || !t.has(f.y_column))
                continue;
            ChartSeries s;
            s.label = o.labels.empty() ? o.runs[k].filename().string() : o.labels[k];
            if (s.label.empty())
                s.label = o.runs[k].parent_path().filename().string();
            for (double v : t.column(f.x_column))
                s.x.push_back(v * f.x_scale);
            for (double v : t.column(f.y_column))
                s.y.push_back(v * f.y_scale);
            chart.series.push_back(std::move(s));
        }
        write_chart(chart, o.output, f.file, o.png);
    }
    return 0;
}

} // namespace crumble
