#include "apps/replay.hpp"
#include "engine/breakage/criteria.hpp"
#include "engine/core/errors.hpp"
#include "io/run_outputs.hpp"

#include <algorithm>
#include <map>

namespace crumble {

namespace {

// The genealogy the breakage events record: who split into whom.
struct Genealogy {
    std::map<std::uint64_t, BreakageEvent> split; // by the id that broke
    std::map<std::uint64_t, std::uint64_t> parent_of;

    explicit Genealogy(const std::vector<BreakageEvent>& events) {
        for (const BreakageEvent& e : events) {
            split[e.parent] = e;
            parent_of[e.children[0]] = e.parent;
            parent_of[e.children[1]] = e.parent;
        }
    }
    std::uint32_t generation_of(std::uint64_t id) const {
        const auto it = parent_of.find(id);
        return it == parent_of.end() ? 0 : split.at(it->second).generation;
    }
    std::uint64_t grain_of(std::uint64_t id) const {
        for (auto it = parent_of.find(id); it != parent_of.end(); it = parent_of.find(id))
            id = it->second;
        return id;
    }
    // Fragments alive at the end (leaves), breakages and deepest generation below `id`.
    void count(std::uint64_t id, std::uint32_t generation, std::uint64_t& leaves,
               std::uint64_t& breakages, std::uint32_t& deepest) const {
        deepest = std::max(deepest, generation);
        const auto it = split.find(id);
        if (it == split.end()) {
            ++leaves;
            return;
        }
        ++breakages;
        for (std::uint64_t c : it->second.children)
            count(c, generation + 1, leaves, breakages, deepest);
    }
    nlohmann::json tree(std::uint64_t id, std::uint32_t generation) const {
        nlohmann::json node = {{"id", id}, {"generation", generation}};
        const auto it = split.find(id);
        if (it != split.end()) {
            const BreakageEvent& e = it->second;
            node["broke_at"] = e.time;
            node["criterion"] = criterion_name(e.criterion);
            node["measure"] = e.measure;
            node["strength"] = e.strength;
            node["position"] = {e.position.x, e.position.y, e.position.z};
            node["children"] = {tree(e.children[0], e.generation),
                                tree(e.children[1], e.generation)};
        }
        return node;
    }
};

} // namespace

int replay_lineage(const std::filesystem::path& file, const LineageOptions& o) {
    TrajectoryReader reader(file);
    const std::vector<BreakageEvent> events = reader.events();
    const Genealogy g(events);
    nlohmann::json out;
    if (o.grain) {
        const std::uint64_t id = *o.grain;
        const bool known = g.split.count(id) || g.parent_of.count(id) ||
                           (reader.frames() > 0 && reader.frame(0).find(id));
        if (!known)
            throw InputError("--grain: particle " + std::to_string(id) +
                             " is not in the trajectory");
        std::uint64_t leaves = 0, breakages = 0;
        std::uint32_t deepest = 0;
        const std::uint32_t generation = g.generation_of(id);
        g.count(id, generation, leaves, breakages, deepest);
        out = {{"grain", g.grain_of(id)}, {"root", id},
               {"breakages", breakages},  {"fragments", leaves},
               {"generations", deepest},  {"tree", g.tree(id, generation)}};
    } else {
        std::map<std::uint64_t, nlohmann::json> per_grain;
        std::map<std::uint32_t, std::uint64_t> by_generation;
        std::uint32_t deepest_all = 0;
        for (const BreakageEvent& e : events) {
            ++by_generation[e.generation];
            deepest_all = std::max(deepest_all, e.generation);
            const std::uint64_t grain = g.grain_of(e.parent);
            if (per_grain.count(grain))
                continue;
            std::uint64_t leaves = 0, breakages = 0;
            std::uint32_t deepest = 0;
            g.count(grain, 0, leaves, breakages, deepest);
            per_grain[grain] = {{"grain", grain},
                                {"breakages", breakages},
                                {"fragments", leaves},
                                {"generations", deepest}};
        }
        std::uint64_t originals = 0;
        if (reader.frames() > 0) {
            const Frame first = reader.frame(0);
            for (std::size_t i = 0; i < first.size(); ++i)
                originals += first.generation_of(i) == 0;
        }
        nlohmann::json generations = nlohmann::json::array();
        for (const auto& [gen, n] : by_generation)
            generations.push_back({{"generation", gen}, {"fragments_made", 2 * n}});
        nlohmann::json grains = nlohmann::json::array();
        for (auto& [id, j] : per_grain)
            grains.push_back(std::move(j));
        out = {{"grains", originals},          {"grains_broken", per_grain.size()},
               {"breakages", events.size()},   {"generations", deepest_all},
               {"by_generation", generations}, {"broken_grains", grains}};
    }
    write_atomically(o.output, [&](std::ostream& s) { s << out.dump(2) << '\n'; });
    return 0;
}

} // namespace crumble
