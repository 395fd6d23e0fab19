#pragma once
// `crumble sweep`: an ensemble of plain `crumble run`s of one scene, the
// product of a seed range and every --vary list, each in DIR/runs/<name>/.
// DIR/sweep.json holds the definition and each realisation's status; it is
// rewritten atomically under DIR/sweep.lock at every change, so local jobs
// and Slurm array tasks can share it. docs/sweeps.md.

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace crumble {

struct SweepOptions {
    std::filesystem::path scene;
    std::filesystem::path output;
    std::string seeds;                  // "", "N" (1..N) or "A..B"
    std::vector<std::string> vary;      // KEY=V1,V2,...
    std::vector<std::string> overrides; // --set KEY=VALUE, in every realisation
    int jobs = 0;                       // realisations at once; 0: cores / threads_per_job
    int threads_per_job = 1;
    // Simulated seconds between each realisation's checkpoints, as
    // output.checkpoint_every; 0: the scene's own. It does not change the
    // bits, so it is how the sweep runs, not what it runs.
    double checkpoint_every = 0;
    bool resume = false;
    bool slurm = false; // write DIR/sweep.sbatch and DIR/collect.sbatch instead of running
    std::string partition, time_limit;
    int cpus_per_task = 0;            // 0: threads_per_job
    int throttle = 0;                 // array tasks at once; 0: no limit
    std::vector<std::string> command; // argv as typed, for sweep.json
};

// One point of the sweep.
struct Realisation {
    std::string name;  // its values: "triaxial.confining_pressure=2e6,run.seed=3"
    std::string group; // the same without the seed: realisations that differ only by seed
    std::vector<std::pair<std::string, std::string>> values; // varied key -> value text
    std::vector<std::string> overrides; // --set list of its run: the sweep's, then its values
};

// The sweep's definition, as parsed and expanded; InputError on bad input.
struct SweepDefinition {
    std::filesystem::path scene; // absolute
    std::string scene_hash;      // of the scene file's text, hex
    std::vector<std::uint64_t> seeds;
    std::vector<std::pair<std::string, std::vector<std::string>>> vary;
    std::vector<std::string> overrides;
    std::vector<Realisation> realisations;
};

// "N" gives 1..N, "A..B" gives A..B; InputError for 0, a reversed range or text.
std::vector<std::uint64_t> parse_seeds(const std::string& text);
// "KEY=V1,V2,..." split at commas outside brackets and quotes.
std::pair<std::string, std::vector<std::string>> parse_vary(const std::string& text);
SweepDefinition define_sweep(const SweepOptions& options);

// The status words of sweep.json.
inline constexpr const char* status_pending = "pending";
inline constexpr const char* status_running = "running";
inline constexpr const char* status_completed = "completed";
inline constexpr const char* status_unstable = "unstable";
inline constexpr const char* status_failed = "failed";

// Holds DIR/sweep.lock (flock) while alive: every read-modify-write of
// sweep.json takes it.
class SweepLock {
public:
    explicit SweepLock(const std::filesystem::path& dir);
    ~SweepLock();
    SweepLock(const SweepLock&) = delete;
    SweepLock& operator=(const SweepLock&) = delete;

private:
    int fd_;
};

bool is_sweep_dir(const std::filesystem::path& dir);
nlohmann::ordered_json read_sweep_file(const std::filesystem::path& dir);
void write_sweep_file(const std::filesystem::path& dir, const nlohmann::ordered_json& sweep);

int sweep_command(const SweepOptions& options);
// One realisation of the sweep in `dir`, as a Slurm array task or a local
// job runs it: continued from its checkpoint when it has one. `threads` 0:
// SLURM_CPUS_PER_TASK, else the sweep's threads per job.
int sweep_run_one(const std::filesystem::path& dir, std::size_t index, int threads);
// DIR/bands/<group>.csv and DIR/summary.csv from the completed realisations.
// Exit status 0 when all completed, 3 when some did not (unstable, failed,
// or, after a Slurm array, cancelled while "running" or never started).
int sweep_collect(const std::filesystem::path& dir);

} // namespace crumble
