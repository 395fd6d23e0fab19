// `crumble sweep collect`: the bands of each group and the summary table of
// a sweep, from its completed realisations. The output depends only on the
// realisations' series and summaries, never on timing, so an interrupted
// and resumed sweep collects to the same bytes.

#include "apps/sweep.hpp"

#include "engine/core/errors.hpp"
#include "io/ensemble.hpp"
#include "io/run_outputs.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <optional>

namespace crumble {

namespace {

using Json = nlohmann::ordered_json;
namespace fs = std::filesystem;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// The axis a protocol's series runs along.
std::string protocol_axis(const std::string& protocol) {
    if (protocol == "triaxial")
        return "axial_strain";
    if (protocol == "oedometer")
        return "stage";
    return "time";
}

struct Figure {
    std::string name;
    double value;
};

// A triaxial run's summary figures: the peak of q and where it falls, and
// the state at 10 % axial strain (the paper's Fig. 9) and at the end.
std::vector<Figure> triaxial_figures(const SeriesTable& t) {
    std::vector<Figure> f;
    const auto& ea = t.column("axial_strain");
    const auto& q = t.column("deviatoric_stress");
    std::optional<std::size_t> peak;
    for (std::size_t k = 0; k < q.size(); ++k)
        if (std::isfinite(q[k]) && (!peak || q[k] > q[*peak]))
            peak = k;
    f.push_back({"peak_q", peak ? q[*peak] : nan});
    f.push_back({"peak_q_axial_strain", peak ? ea[*peak] : nan});
    const char* at[] = {"deviatoric_stress", "volumetric_strain", "void_ratio",
                        "breakages",         "originals_broken",  "broken_mass_fraction"};
    const double tolerance = axis_tolerance({&t}, "axial_strain");
    for (const char* c : at)
        f.push_back({std::string(c) + "_10pct",
                     t.has(c) ? value_at(t, "axial_strain", c, 0.1, tolerance) : nan});
    f.push_back({"axial_strain_end", ea.empty() ? nan : ea.back()});
    for (const char* c : at)
        f.push_back({std::string(c) + "_end", t.has(c) && t.rows() ? t.column(c).back() : nan});
    return f;
}

// Any other run: the last row of every column.
std::vector<Figure> final_figures(const SeriesTable& t) {
    std::vector<Figure> f;
    for (std::size_t k = 0; k < t.names.size(); ++k)
        f.push_back({t.names[k] + "_end", t.rows() ? t.columns[k].back() : nan});
    return f;
}

std::string number(double v) {
    if (!std::isfinite(v))
        return "";
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", v);
    return text;
}

// A CSV cell: quoted when it holds a comma or a quote.
std::string cell(const std::string& text) {
    if (text.find_first_of(",\"\n") == std::string::npos)
        return text;
    std::string out = "\"";
    for (char c : text)
        out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
}

struct Row {
    std::string kind, name, group, status;
    std::map<std::string, std::string> values;
    std::map<std::string, double> figures;
};

} // namespace

int sweep_collect(const fs::path& dir) {
    Json sweep;
    {
        SweepLock lock(dir);
        sweep = read_sweep_file(dir);
    }
    std::vector<std::string> keys; // the varied keys, seed last
    for (const Json& v : sweep["definition"]["vary"])
        keys.push_back(v["key"]);
    if (!sweep["definition"]["seeds"].empty())
        keys.push_back("run.seed");

    std::vector<std::string> groups, figure_names;
    std::map<std::string, std::vector<SeriesTable>> tables;
    std::map<std::string, std::string> axis_of;
    std::vector<Row> rows;
    for (const Json& r : sweep["realisations"]) {
        Row row{"realisation", r["name"], r["group"], r["status"], {}, {}};
        for (const auto& [key, value] : r["values"].items())
            row.values[key] = value.get<std::string>();
        if (std::find(groups.begin(), groups.end(), row.group) == groups.end())
            groups.push_back(row.group);
        if (row.status == status_completed) {
            const fs::path run = dir / r["output"].get<std::string>();
            std::ifstream in(run / "summary.json");
            const auto summary = nlohmann::json::parse(in, nullptr, false);
            if (!summary.is_object())
                throw InputError((run / "summary.json").string() + ": cannot read");
            const std::string protocol = summary.value("protocol", "none");
            SeriesTable t = read_series_table(run / "series.csv");
            const std::vector<Figure> figures =
                protocol == "triaxial" ? triaxial_figures(t) : final_figures(t);
            for (const Figure& f : figures) {
                if (std::find(figure_names.begin(), figure_names.end(), f.name) ==
                    figure_names.end())
                    figure_names.push_back(f.name);
                row.figures[f.name] = f.value;
            }
            axis_of.emplace(row.group, protocol_axis(protocol));
            tables[row.group].push_back(std::move(t));
        }
        rows.push_back(std::move(row));
    }

    std::error_code ec;
    fs::create_directories(dir / "bands", ec);
    std::size_t written = 0;
    for (const std::string& g : groups) {
        if (!tables.count(g))
            continue;
        std::vector<const SeriesTable*> members;
        for (const SeriesTable& t : tables[g])
            members.push_back(&t);
        const Bands bands = compute_bands(members, axis_of[g]);
        write_atomically(dir / "bands" / (g + ".csv"),
                         [&](std::ostream& out) { write_bands_csv(out, bands); });
        ++written;
    }

    // A mean and a deviation row per group, over its completed realisations.
    std::vector<Row> table;
    for (const std::string& g : groups) {
        Row mean{"mean", "", g, "", {}, {}}, dev{"std", "", g, "", {}, {}};
        std::size_t members = 0, completed = 0;
        for (const Row& r : rows) {
            if (r.group != g)
                continue;
            table.push_back(r);
            ++members;
            completed += r.status == status_completed;
            for (const auto& [key, value] : r.values)
                if (key != "run.seed")
                    mean.values[key] = dev.values[key] = value;
        }
        mean.status = dev.status =
            std::to_string(completed) + " of " + std::to_string(members) + " completed";
        for (const std::string& f : figure_names) {
            std::vector<double> v;
            for (const Row& r : rows)
                if (r.group == g && r.figures.count(f))
                    v.push_back(r.figures.at(f));
            const MeanDev m = mean_and_deviation(v);
            mean.figures[f] = m.mean;
            dev.figures[f] = m.std_dev;
        }
        table.push_back(std::move(mean));
        table.push_back(std::move(dev));
    }
    write_atomically(dir / "summary.csv", [&](std::ostream& out) {
        out << "kind,group,name,status";
        for (const std::string& k : keys)
            out << ',' << cell(k);
        for (const std::string& f : figure_names)
            out << ',' << f;
        out << '\n';
        for (const Row& r : table) {
            out << r.kind << ',' << cell(r.group) << ',' << cell(r.name) << ',' << cell(r.status);
            for (const std::string& k : keys)
                out << ',' << (r.values.count(k) ? cell(r.values.at(k)) : "");
            for (const std::string& f : figure_names)
                out << ',' << (r.figures.count(f) ? number(r.figures.at(f)) : "");
            out << '\n';
        }
    });
    std::map<std::string, std::size_t> count;
    for (const Row& r : rows)
        ++count[r.status];
    std::string others;
    for (const auto& [status, n] : count)
        if (status != status_completed)
            others += ", " + std::to_string(n) + " " + status;
    std::fprintf(stderr,
                 "crumble sweep collect: %zu of %zu realisations completed%s; %zu group%s "
                 "banded; %s\n",
                 count[status_completed], rows.size(), others.c_str(), written,
                 written == 1 ? "" : "s", (dir / "summary.csv").c_str());
    // A collect job runs after every array task has ended, so a realisation
    // still "running" or "pending" then was cancelled or never started.
    return count[status_completed] == rows.size() ? 0 : 3;
}

} // namespace crumble
