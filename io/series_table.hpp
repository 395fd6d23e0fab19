#pragma once
// A series.csv read back: named numeric columns, an empty cell as NaN (an
// undefined value, such as the dilatancy of a first row). Shared by the
// charts, the ensemble bands and the summary figures of a sweep.

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace crumble {

struct SeriesTable {
    std::vector<std::string> names;           // in the file's order
    std::vector<std::vector<double>> columns; // columns[k] holds names[k]'s rows

    std::size_t rows() const { return columns.empty() ? 0 : columns.front().size(); }
    bool has(const std::string& name) const;
    // The column named `name`; throws std::out_of_range naming it otherwise.
    const std::vector<double>& column(const std::string& name) const;
};

// Reads `path`, or `path`.zst (zstd, as a study archive keeps a series) when
// only that exists; InputError on a missing file, a ragged row or a cell that
// is not a number.
SeriesTable read_series_table(const std::filesystem::path& path);
// Whether read_series_table(path) finds a file.
bool series_table_exists(const std::filesystem::path& path);

// The value of `column` at `axis` = x: the row's own value where a row sits
// within `tolerance` of x, else linear interpolation between the rows on
// either side. NaN outside the axis's range or where a neighbour is NaN.
// The axis must not decrease.
double value_at(const SeriesTable& table, const std::string& axis, const std::string& column,
                double x, double tolerance);

} // namespace crumble
