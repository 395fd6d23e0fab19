#pragma once
// Bands over an ensemble: the series of realisations that differ only by
// seed, aligned on the protocol's own axis (axial strain, stress stage,
// time) by value, and each column's mean, standard deviation, minimum,
// maximum and count at every axis value.

#include "io/series_table.hpp"

#include <cstddef>
#include <ostream>
#include <string>
#include <vector>

namespace crumble {

struct BandColumn {
    std::string name;
    std::vector<double> mean, std_dev, min, max; // NaN where no realisation has a value
    std::vector<std::size_t> count;              // realisations with a value at that row
};

struct Bands {
    std::string axis;
    std::vector<double> x; // the merged axis values
    std::vector<BandColumn> columns;
};

// Two axis values closer than this are one: `relative` of the largest |value|
// seen. Realisations' strains differ in their last bits (each specimen has
// its own height), so exact matching would split every row.
double axis_tolerance(const std::vector<const SeriesTable*>& tables, const std::string& axis,
                      double relative = 1e-9);

// The union of every table's axis values, ascending, each value within
// `tolerance` of the last one kept merged into it.
std::vector<double> merged_axis(const std::vector<const SeriesTable*>& tables,
                                const std::string& axis, double tolerance);

// At each merged axis value, each realisation contributes its row there or,
// between two of its rows, the linear interpolation (io/series_table.hpp);
// nothing outside its own range. The standard deviation is the sample one
// (n - 1), NaN for a single value. Columns: every column but the axis, in
// the order first seen.
Bands compute_bands(const std::vector<const SeriesTable*>& tables, const std::string& axis);

// CSV: the axis, then NAME_mean, NAME_std, NAME_min, NAME_max, NAME_count per
// column; an undefined value is an empty cell. Numbers round-trip (17 digits).
void write_bands_csv(std::ostream& out, const Bands& bands);

// The mean and sample standard deviation of the finite values in `v`
// (NaN where there are none, or, for the deviation, one).
struct MeanDev {
    double mean, std_dev;
    std::size_t count;
};
MeanDev mean_and_deviation(const std::vector<double>& v);

} // namespace crumble
