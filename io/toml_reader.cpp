#include "io/toml_reader.hpp"

#include "engine/core/errors.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace crumble {

namespace {

std::string type_name(const toml::node& n) {
    switch (n.type()) {
    case toml::node_type::table:
        return "a table";
    case toml::node_type::array:
        return "an array";
    case toml::node_type::string:
        return "a string";
    case toml::node_type::integer:
        return "an integer";
    case toml::node_type::floating_point:
        return "a number";
    case toml::node_type::boolean:
        return "a boolean";
    default:
        return "a date or time";
    }
}

// Edits (insertions, deletions, substitutions, swaps of neighbours) that
// turn `a` into `b`: "eveyr" is one from "every".
std::size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
    for (std::size_t i = 0; i <= a.size(); ++i)
        d[i][0] = i;
    for (std::size_t j = 0; j <= b.size(); ++j)
        d[0][j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i)
        for (std::size_t j = 1; j <= b.size(); ++j) {
            d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1,
                                d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
                d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
        }
    return d[a.size()][b.size()];
}

std::optional<double> as_number(const toml::node& n) {
    if (auto v = n.value_exact<double>())
        return *v;
    if (auto v = n.value_exact<std::int64_t>())
        return static_cast<double>(*v);
    return std::nullopt;
}

} // namespace

TomlTable::TomlTable(const toml::table& table, std::string path, std::string source)
    : table_(table), path_(std::move(path)), source_(std::move(source)) {}

std::string TomlTable::where(const std::string& key) const {
    const toml::node* n = table_.get(key);
    const toml::source_region& region = n ? n->source() : table_.source();
    std::ostringstream s;
    if (region.begin.line > 0)
        s << source_ << ":" << region.begin.line << ": ";
    else
        s << "--set ";
    s << (path_.empty() ? key : key.empty() ? path_ : path_ + "." + key);
    return s.str();
}

void TomlTable::fail(const std::string& key, const std::string& reason) const {
    throw InputError(where(key) + ": " + reason);
}

const toml::node& TomlTable::at(const std::string& key) {
    read_.insert(key);
    return *table_.get(key);
}

const toml::node* TomlTable::node(const std::string& key) {
    if (!has(key))
        return nullptr;
    return &at(key);
}

std::optional<double> TomlTable::number(const std::string& key) {
    if (!has(key))
        return std::nullopt;
    const toml::node& n = at(key);
    auto v = as_number(n);
    if (!v)
        fail(key, "expected a number, got " + type_name(n));
    if (!std::isfinite(*v))
        fail(key, "must be a finite number");
    return v;
}

double TomlTable::required_number(const std::string& key) {
    if (!has(key))
        fail(key, "is required");
    return *number(key);
}

std::optional<double> TomlTable::positive(const std::string& key) {
    const auto v = number(key);
    if (v && !(*v > 0.0))
        fail(key, "must be positive, got " + number_text(*v));
    return v;
}

std::optional<double> TomlTable::non_negative(const std::string& key) {
    const auto v = number(key);
    if (v && !(*v >= 0.0))
        fail(key, "must not be negative, got " + number_text(*v));
    return v;
}

std::optional<std::uint64_t> TomlTable::count(const std::string& key) {
    const auto v = integer(key);
    if (v && *v < 0)
        fail(key, "must not be negative, got " + std::to_string(*v));
    return v ? std::optional(static_cast<std::uint64_t>(*v)) : std::nullopt;
}

std::optional<std::uint64_t> TomlTable::positive_count(const std::string& key) {
    const auto v = integer(key);
    if (v && *v <= 0)
        fail(key, "must be a positive integer, got " + std::to_string(*v));
    return v ? std::optional(static_cast<std::uint64_t>(*v)) : std::nullopt;
}

std::optional<std::int64_t> TomlTable::integer(const std::string& key) {
    if (!has(key))
        return std::nullopt;
    const toml::node& n = at(key);
    auto v = n.value_exact<std::int64_t>();
    if (!v)
        fail(key, "expected an integer, got " + type_name(n));
    return v;
}

std::optional<std::string> TomlTable::string(const std::string& key) {
    if (!has(key))
        return std::nullopt;
    const toml::node& n = at(key);
    auto v = n.value_exact<std::string>();
    if (!v)
        fail(key, "expected a string, got " + type_name(n));
    return v;
}

std::string TomlTable::quoted_list(const std::vector<std::string>& texts) {
    std::string list;
    for (std::size_t k = 0; k < texts.size(); ++k) {
        if (k > 0)
            list += k + 1 == texts.size() ? " or " : ", ";
        list += "\"" + texts[k] + "\"";
    }
    return list;
}

std::string TomlTable::required_string(const std::string& key) {
    if (!has(key))
        fail(key, "is required");
    return *string(key);
}

std::optional<bool> TomlTable::boolean(const std::string& key) {
    if (!has(key))
        return std::nullopt;
    const toml::node& n = at(key);
    auto v = n.value_exact<bool>();
    if (!v)
        fail(key, "expected true or false, got " + type_name(n));
    return v;
}

std::optional<Vec3> TomlTable::vec3(const std::string& key) {
    if (!has(key))
        return std::nullopt;
    const toml::node& n = at(key);
    const toml::array* a = n.as_array();
    if (!a || a->size() != 3)
        fail(key, "expected an array of three numbers");
    double v[3];
    for (std::size_t k = 0; k < 3; ++k) {
        auto x = as_number(*a->get(k));
        if (!x)
            fail(key, "expected an array of three numbers");
        if (!std::isfinite(*x))
            fail(key, "must hold finite numbers");
        v[k] = *x;
    }
    return Vec3{v[0], v[1], v[2]};
}

std::optional<std::vector<std::string>> TomlTable::strings(const std::string& key) {
    if (!has(key))
        return std::nullopt;
    const toml::array* a = at(key).as_array();
    if (!a)
        fail(key, "expected an array of strings");
    std::vector<std::string> out;
    for (const toml::node& e : *a) {
        auto s = e.value_exact<std::string>();
        if (!s)
            fail(key, "expected an array of strings");
        out.push_back(*s);
    }
    return out;
}

std::optional<std::vector<std::int64_t>> TomlTable::integers(const std::string& key,
                                                             std::size_t count) {
    if (!has(key))
        return std::nullopt;
    const toml::array* a = at(key).as_array();
    const std::string what = "expected an array of " + std::to_string(count) + " integers";
    if (!a || a->size() != count)
        fail(key, what);
    std::vector<std::int64_t> out;
    for (const toml::node& e : *a) {
        auto v = e.value_exact<std::int64_t>();
        if (!v)
            fail(key, what);
        out.push_back(*v);
    }
    return out;
}

std::optional<TomlTable> TomlTable::table(const std::string& key) {
    if (!has(key))
        return std::nullopt;
    const toml::node& n = at(key);
    const toml::table* t = n.as_table();
    if (!t)
        fail(key, "expected a table, got " + type_name(n));
    return TomlTable(*t, path_.empty() ? key : path_ + "." + key, source_);
}

std::vector<TomlTable> TomlTable::array_of_tables(const std::string& key) {
    std::vector<TomlTable> out;
    if (!has(key))
        return out;
    const toml::node& n = at(key);
    const toml::array* a = n.as_array();
    if (!a)
        fail(key, "expected an array of tables ([[" + key + "]]), got " + type_name(n));
    for (std::size_t k = 0; k < a->size(); ++k) {
        const toml::table* t = a->get(k)->as_table();
        if (!t)
            fail(key, "expected an array of tables ([[" + key + "]])");
        out.emplace_back(*t, (path_.empty() ? key : path_ + "." + key) + "." + std::to_string(k),
                         source_);
    }
    return out;
}

void TomlTable::finish() const {
    for (auto&& [k, v] : table_) {
        const std::string key(k.str());
        if (read_.count(key))
            continue;
        std::string nearest;
        std::size_t best = 3;
        for (const std::string& known : asked_) {
            const std::size_t d = edit_distance(key, known);
            if (d < best && d < key.size()) {
                best = d;
                nearest = known;
            }
        }
        if (nearest.empty())
            fail(key, "unknown key");
        fail(key, "unknown key; did you mean " + (path_.empty() ? nearest : path_ + "." + nearest) +
                      "?");
    }
}

void apply_override(toml::table& root, const std::string& assignment) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0)
        throw InputError("--set " + assignment + ": expected KEY=VALUE");
    const std::string key = assignment.substr(0, eq);
    const std::string text = assignment.substr(eq + 1);

    toml::table holder;
    try {
        holder = toml::parse("v = " + text);
    } catch (const toml::parse_error&) {
        holder = toml::table{{"v", text}};
    }

    std::vector<std::string> parts;
    std::stringstream ss(key);
    for (std::string part; std::getline(ss, part, '.');) {
        if (part.empty())
            throw InputError("--set " + assignment + ": empty segment in key '" + key + "'");
        parts.push_back(part);
    }

    toml::node* current = &root;
    for (std::size_t k = 0; k + 1 < parts.size(); ++k) {
        const std::string& part = parts[k];
        if (toml::table* t = current->as_table()) {
            if (!t->contains(part)) {
                // A table can be made up; an entry of an array of tables cannot.
                const std::string& next = parts[k + 1];
                if (std::all_of(next.begin(), next.end(),
                                [](char c) { return c >= '0' && c <= '9'; }))
                    throw InputError("--set " + assignment + ": the scene has no [[" + part +
                                     "]] to index (" + next +
                                     " indexes an array of tables it has)");
                t->insert(part, toml::table{});
            }
            current = t->get(part);
        } else if (toml::array* a = current->as_array()) {
            std::size_t index = 0;
            try {
                index = std::stoul(part);
            } catch (const std::exception&) {
                throw InputError("--set " + assignment + ": '" + part + "' must index the array '" +
                                 parts[k - 1] + "'");
            }
            if (index >= a->size())
                throw InputError("--set " + assignment + ": index " + part + " is past the " +
                                 std::to_string(a->size()) + " entries of '" + parts[k - 1] + "'");
            current = a->get(index);
        } else {
            throw InputError("--set " + assignment + ": '" + parts[k - 1] + "' is not a table");
        }
    }
    toml::table* target = current->as_table();
    if (!target)
        throw InputError("--set " + assignment + ": '" + parts[parts.size() - 2] +
                         "' is not a table");
    holder.get("v")->visit([&](auto&& v) { target->insert_or_assign(parts.back(), v); });
}

} // namespace crumble
