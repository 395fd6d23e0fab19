#include "io/ensemble.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace crumble {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

void put_number(std::ostream& out, double v) {
    if (!std::isfinite(v))
        return; // empty: undefined
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", v);
    out << text;
}

} // namespace

MeanDev mean_and_deviation(const std::vector<double>& v) {
    double sum = 0.0;
    std::size_t n = 0;
    for (double x : v)
        if (std::isfinite(x))
            sum += x, ++n;
    if (n == 0)
        return {nan, nan, 0};
    const double mean = sum / static_cast<double>(n);
    if (n == 1)
        return {mean, nan, 1};
    double squares = 0.0;
    for (double x : v)
        if (std::isfinite(x))
            squares += (x - mean) * (x - mean);
    return {mean, std::sqrt(squares / static_cast<double>(n - 1)), n};
}

double axis_tolerance(const std::vector<const SeriesTable*>& tables, const std::string& axis,
                      double relative) {
    double largest = 0.0;
    for (const SeriesTable* t : tables)
        if (t->has(axis))
            for (double v : t->column(axis))
                if (std::isfinite(v))
                    largest = std::max(largest, std::abs(v));
    return relative * largest;
}

std::vector<double> merged_axis(const std::vector<const SeriesTable*>& tables,
                                const std::string& axis, double tolerance) {
    std::vector<double> all;
    for (const SeriesTable* t : tables)
        if (t->has(axis))
            for (double v : t->column(axis))
                if (std::isfinite(v))
                    all.push_back(v);
    std::sort(all.begin(), all.end());
    std::vector<double> kept;
    for (double v : all)
        if (kept.empty() || v - kept.back() > tolerance)
            kept.push_back(v);
    return kept;
}

Bands compute_bands(const std::vector<const SeriesTable*>& tables, const std::string& axis) {
    Bands b;
    b.axis = axis;
    const double tolerance = axis_tolerance(tables, axis);
    b.x = merged_axis(tables, axis, tolerance);
    for (const SeriesTable* t : tables)
        for (const std::string& name : t->names)
            if (name != axis && std::none_of(b.columns.begin(), b.columns.end(),
                                             [&](const BandColumn& c) { return c.name == name; }))
                b.columns.push_back({name, {}, {}, {}, {}, {}});
    std::vector<double> values;
    for (BandColumn& c : b.columns)
        for (double x : b.x) {
            values.clear();
            for (const SeriesTable* t : tables)
                if (t->has(axis) && t->has(c.name))
                    values.push_back(value_at(*t, axis, c.name, x, tolerance));
            const MeanDev m = mean_and_deviation(values);
            double lo = nan, hi = nan;
            for (double v : values)
                if (std::isfinite(v)) {
                    lo = std::isfinite(lo) ? std::min(lo, v) : v;
                    hi = std::isfinite(hi) ? std::max(hi, v) : v;
                }
            c.mean.push_back(m.mean);
            c.std_dev.push_back(m.std_dev);
            c.min.push_back(lo);
            c.max.push_back(hi);
            c.count.push_back(m.count);
        }
    return b;
}

void write_bands_csv(std::ostream& out, const Bands& b) {
    out << b.axis;
    for (const BandColumn& c : b.columns)
        out << ',' << c.name << "_mean," << c.name << "_std," << c.name << "_min," << c.name
            << "_max," << c.name << "_count";
    out << '\n';
    for (std::size_t r = 0; r < b.x.size(); ++r) {
        put_number(out, b.x[r]);
        for (const BandColumn& c : b.columns) {
            for (const std::vector<double>* v : {&c.mean, &c.std_dev, &c.min, &c.max}) {
                out << ',';
                put_number(out, (*v)[r]);
            }
            out << ',' << c.count[r];
        }
        out << '\n';
    }
}

} // namespace crumble
