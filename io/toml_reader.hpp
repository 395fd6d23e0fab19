#pragma once
// Reading a TOML table key by key. Every read marks its key as known; a table
// is finished by `finish()`, which refuses any key that nothing read and
// suggests the nearest key that was asked for. Every error names the file,
// the line, the key as `--set` spells it (particle.0.radius) and the reason.

#include "kernels/vec3.hpp"

#include <toml++/toml.h>

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace crumble {

class TomlTable {
public:
    TomlTable(const toml::table& table, std::string path, std::string source);

    bool has(const std::string& key) const {
        asked_.insert(key);
        return table_.contains(key);
    }

    std::optional<double> number(const std::string& key);
    double number(const std::string& key, double fallback) {
        return number(key).value_or(fallback);
    }
    double required_number(const std::string& key);
    // Numbers and integers of the sign a key demands: the value, or
    // `fallback` (empty) when the key is absent. A value of the wrong sign
    // fails: "must be positive, got 0", "must not be negative, got -1",
    // "must be a positive integer, got 0".
    std::optional<double> positive(const std::string& key);
    double positive(const std::string& key, double fallback) {
        return positive(key).value_or(fallback);
    }
    std::optional<double> non_negative(const std::string& key);
    double non_negative(const std::string& key, double fallback) {
        return non_negative(key).value_or(fallback);
    }
    std::optional<std::uint64_t> count(const std::string& key); // an integer >= 0
    std::uint64_t count(const std::string& key, std::uint64_t fallback) {
        return count(key).value_or(fallback);
    }
    std::optional<std::uint64_t> positive_count(const std::string& key); // an integer > 0
    std::uint64_t positive_count(const std::string& key, std::uint64_t fallback) {
        return positive_count(key).value_or(fallback);
    }
    std::optional<std::int64_t> integer(const std::string& key);
    std::optional<std::string> string(const std::string& key);
    std::string required_string(const std::string& key);
    std::optional<bool> boolean(const std::string& key);
    // A string naming one of `options` (in the order the error lists them):
    // its value, or `fallback` when the key is absent. Anything else fails
    // with `must be "a", "b" or "c", got "x"`.
    template <class E>
    E choice(const std::string& key, std::initializer_list<std::pair<const char*, E>> options,
             E fallback) {
        std::vector<std::string> names;
        for (const auto& option : options)
            names.emplace_back(option.first);
        const std::size_t k = choice(key, names, names.size());
        return k == names.size() ? fallback : options.begin()[k].second;
    }
    // The same for a key without a default ("is required" when absent).
    template <class E>
    E required_choice(const std::string& key,
                      std::initializer_list<std::pair<const char*, E>> options) {
        if (!has(key))
            fail(key, "is required");
        return choice(key, options, options.begin()->second);
    }
    // The same over names known at run time: the index of the one given,
    // or `fallback`.
    std::size_t choice(const std::string& key, const std::vector<std::string>& names,
                       std::size_t fallback) {
        const auto name = string(key);
        if (!name)
            return fallback;
        for (std::size_t k = 0; k < names.size(); ++k)
            if (*name == names[k])
                return k;
        fail(key, "must be " + quoted_list(names) + ", got \"" + *name + "\"");
    }
    std::optional<Vec3> vec3(const std::string& key);
    std::optional<std::vector<std::string>> strings(const std::string& key);
    std::optional<std::vector<std::int64_t>> integers(const std::string& key, std::size_t count);
    // The raw node, for values of several possible types (dt = 1e-7 | "auto").
    const toml::node* node(const std::string& key);

    // A sub-table; `key` is marked as read.
    std::optional<TomlTable> table(const std::string& key);
    // The tables of an array of tables ([[particle]]), named "particle.0"...
    std::vector<TomlTable> array_of_tables(const std::string& key);

    // Throws on the first key no read asked for ("did you mean ...?" when a
    // key that was asked for is within two edits of it).
    void finish() const;

    [[noreturn]] void fail(const std::string& key, const std::string& reason) const;
    std::string where(const std::string& key) const; // "scene.toml:12: run.dt"
    const std::string& path() const { return path_; }
    const std::string& source() const { return source_; }

private:
    const toml::node& at(const std::string& key);
    static std::string quoted_list(const std::vector<std::string>& texts); // "a", "b" or "c"

    const toml::table& table_;
    std::string path_;
    std::string source_;
    std::set<std::string> read_;
    mutable std::set<std::string> asked_; // every key looked for, present or not
};

// Applies a --set KEY=VALUE override in place. KEY is a dotted path; an
// integer segment indexes an array of tables (wall.1.velocity). VALUE is read
// as a TOML value, or as a bare string when it is not one (damping=local).
void apply_override(toml::table& root, const std::string& assignment);

} // namespace crumble
