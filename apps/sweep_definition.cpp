#include "apps/sweep.hpp"

#include "engine/core/errors.hpp"
#include "io/checkpoint.hpp"
#include "io/run_outputs.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

namespace crumble {

namespace {

std::uint64_t parse_count(const std::string& text, const std::string& whole) {
    std::uint64_t v = 0;
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (text.empty() || ec != std::errc() || ptr != end)
        throw InputError("--seeds " + whole + ": expected N (seeds 1..N) or A..B, with A <= B");
    return v;
}

// A value as it reads in a directory name: without the quotes of a TOML
// string, and no '/'.
std::string name_text(const std::string& value) {
    std::string v = value;
    if (v.size() >= 2 && v.front() == '"' && v.back() == '"')
        v = v.substr(1, v.size() - 2);
    for (char& c : v)
        if (c == '/' || static_cast<unsigned char>(c) < 0x20)
            c = '_';
    return v;
}

std::string hex(std::uint64_t v) {
    char text[17];
    std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(v));
    return text;
}

} // namespace

std::vector<std::uint64_t> parse_seeds(const std::string& text) {
    std::uint64_t first = 1, last = 0;
    const auto dots = text.find("..");
    if (dots == std::string::npos) {
        last = parse_count(text, text);
        if (last == 0)
            throw InputError("--seeds 0: give at least one seed (N means seeds 1..N)");
    } else {
        first = parse_count(text.substr(0, dots), text);
        last = parse_count(text.substr(dots + 2), text);
        if (last < first)
            throw InputError("--seeds " + text + ": the range is reversed (A..B needs A <= B)");
    }
    if (last - first >= 1000000)
        throw InputError("--seeds " + text + ": more than a million seeds");
    std::vector<std::uint64_t> seeds;
    for (std::uint64_t s = first; s <= last; ++s)
        seeds.push_back(s);
    return seeds;
}

std::pair<std::string, std::vector<std::string>> parse_vary(const std::string& text) {
    const auto eq = text.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
        throw InputError("--vary " + text + ": expected KEY=V1,V2,...");
    std::pair<std::string, std::vector<std::string>> out{text.substr(0, eq), {}};
    int depth = 0;
    bool quoted = false;
    std::string value;
    for (std::size_t k = eq + 1; k <= text.size(); ++k) {
        const char c = k < text.size() ? text[k] : ',';
        if (c == '"')
            quoted = !quoted;
        else if (!quoted && (c == '[' || c == '{'))
            ++depth;
        else if (!quoted && (c == ']' || c == '}'))
            --depth;
        if (c == ',' && depth == 0 && !quoted) {
            if (value.empty())
                throw InputError("--vary " + text + ": an empty value");
            out.second.push_back(value);
            value.clear();
        } else {
            value += c;
        }
    }
    std::set<std::string> seen;
    for (const std::string& v : out.second)
        if (!seen.insert(v).second)
            throw InputError("--vary " + text + ": the value " + v + " is given twice");
    return out;
}

SweepDefinition define_sweep(const SweepOptions& o) {
    SweepDefinition d;
    std::error_code ec;
    d.scene = std::filesystem::weakly_canonical(std::filesystem::absolute(o.scene), ec);
    if (ec)
        d.scene = std::filesystem::absolute(o.scene);
    if (std::filesystem::is_directory(d.scene, ec))
        throw InputError(o.scene.string() + ": is a directory, not a scene file");
    std::ifstream in(d.scene, std::ios::binary);
    if (!in)
        throw InputError(o.scene.string() +
                         ": cannot open the scene file: " + std::strerror(errno));
    std::stringstream text;
    text << in.rdbuf();
    d.scene_hash = hex(scene_hash(text.str()));
    if (!o.seeds.empty())
        d.seeds = parse_seeds(o.seeds);
    d.overrides = o.overrides;

    std::set<std::string> keys;
    for (const std::string& s : o.overrides)
        keys.insert(s.substr(0, s.find('=')));
    for (const std::string& v : o.vary) {
        auto parsed = parse_vary(v);
        if (parsed.first == "run.seed")
            throw InputError("--vary run.seed: give seeds with --seeds A..B");
        if (!keys.insert(parsed.first).second)
            throw InputError("--vary " + parsed.first +
                             ": the key is given twice (--vary or --set)");
        d.vary.push_back(std::move(parsed));
    }
    if (!d.seeds.empty() && keys.count("run.seed"))
        throw InputError("--set run.seed: the seeds come from --seeds; give one of them");

    // The product, the first --vary outermost, the seed innermost: a group's
    // realisations stand together.
    std::vector<std::size_t> at(d.vary.size(), 0);
    std::set<std::string> names;
    for (bool more = true; more;) {
        Realisation base;
        base.overrides = d.overrides;
        for (std::size_t k = 0; k < d.vary.size(); ++k) {
            const std::string& key = d.vary[k].first;
            const std::string& value = d.vary[k].second[at[k]];
            base.values.emplace_back(key, value);
            base.overrides.push_back(key + "=" + value);
            base.group += (k ? "," : "") + key + "=" + name_text(value);
        }
        const std::vector<std::uint64_t> seeds =
            d.seeds.empty() ? std::vector<std::uint64_t>{0} : d.seeds;
        for (std::uint64_t seed : seeds) {
            Realisation r = base;
            r.name = r.group;
            if (!d.seeds.empty()) {
                const std::string s = std::to_string(seed);
                r.values.emplace_back("run.seed", s);
                r.overrides.push_back("run.seed=" + s);
                r.name += (r.name.empty() ? "" : ",") + std::string("run.seed=") + s;
            }
            if (r.name.empty())
                r.name = "default";
            if (r.group.empty())
                r.group = "all";
            if (!names.insert(r.name).second)
                throw InputError("--vary: two realisations would share the name '" + r.name + "'");
            d.realisations.push_back(std::move(r));
        }
        more = false;
        for (std::size_t k = d.vary.size(); k-- > 0;) {
            if (++at[k] < d.vary[k].second.size()) {
                more = true;
                break;
            }
            at[k] = 0;
        }
    }
    return d;
}

SweepLock::SweepLock(const std::filesystem::path& dir)
    : fd_(::open((dir / "sweep.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
    if (fd_ < 0)
        throw std::runtime_error((dir / "sweep.lock").string() + ": " + std::strerror(errno));
    while (::flock(fd_, LOCK_EX) != 0)
        if (errno != EINTR)
            throw std::runtime_error((dir / "sweep.lock").string() + ": " + std::strerror(errno));
}

SweepLock::~SweepLock() {
    ::close(fd_);
}

bool is_sweep_dir(const std::filesystem::path& dir) {
    std::error_code ec;
    return std::filesystem::exists(dir / "sweep.json", ec);
}

nlohmann::ordered_json read_sweep_file(const std::filesystem::path& dir) {
    const std::filesystem::path path = dir / "sweep.json";
    std::ifstream in(path);
    if (!in)
        throw InputError(path.string() + ": cannot open: " + std::strerror(errno) + " (is " +
                         dir.string() + " a sweep directory?)");
    auto sweep = nlohmann::ordered_json::parse(in, nullptr, false);
    if (!sweep.is_object() || !sweep.contains("realisations"))
        throw InputError(path.string() + ": not a sweep file");
    return sweep;
}

void write_sweep_file(const std::filesystem::path& dir, const nlohmann::ordered_json& sweep) {
    write_atomically(dir / "sweep.json", [&](std::ostream& out) { out << sweep.dump(2) << '\n'; });
}

} // namespace crumble
