#pragma once
// What `crumble run` writes into its output directory: series.csv (one row
// per record), frames.csv (the interim trajectory, see
// docs/trajectory-format.md) and, last, summary.json. A run is complete when
// summary.json says so; files are written under temporary names and renamed
// into place, so nothing half-written carries a final name.

#include "engine/simulation.hpp"
#include "io/scene.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace crumble {

// Makes `dir` ready for a new run. Refuses (InputError) a directory that holds
// a previous run unless `force`, in which case that run's files are removed.
void prepare_output_dir(const std::filesystem::path& dir, bool force);

// A CSV file written under "<name>.partial" and renamed on commit().
class CsvWriter {
public:
    CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& header);
    void row(const std::vector<double>& values);
    void flush() { out_.flush(); } // so a run in progress (or killed) shows its rows
    void commit();

private:
    std::filesystem::path path_, partial_;
    std::ofstream out_;
};

std::vector<std::string> series_header(const Simulation& sim);
std::vector<double> series_row(const Simulation& sim);

std::vector<std::string> frame_header(const Scene& scene);
// Appends one frame: a row per particle, led by the frame number and time.
void write_frame(CsvWriter& out, const Scene& scene, const Simulation& sim, std::uint64_t frame);

// Writes `value` to `path` atomically (temporary file, then rename).
void write_json(const std::filesystem::path& path, const nlohmann::json& value);

} // namespace crumble
