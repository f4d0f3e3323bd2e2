// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/common/params.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>

#include <nlohmann/json.hpp>
#include <sstream>
#include <utility>

#include "tools/common/errors.hpp"

namespace fovea::cli {
namespace {

using nlohmann::json;

std::string join(const std::vector<std::string>& items, const char* sep) {
    std::string out;
    for (const auto& s : items) out += (out.empty() ? "" : sep) + s;
    return out;
}

std::string counts_text(const std::vector<std::size_t>& counts) {
    std::vector<std::string> parts;
    for (auto c : counts) parts.push_back(std::to_string(c));
    return join(parts, " or ");
}

// Problems are reported as "expected ..." so the caller can prefix the
// option name (CLI) or JSON path (pipelines).
struct BadValue {
    std::string why;
};

double parse_double(const std::string& text) {
    double v = 0.0;
    const char* end = text.data() + text.size();
    auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (ec != std::errc() || ptr != end || !std::isfinite(v)) throw BadValue{"expected a number, got '" + text + "'"};
    return v;
}

int parse_int(const std::string& text) {
    int v = 0;
    const char* end = text.data() + text.size();
    auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (ec != std::errc() || ptr != end) throw BadValue{"expected an integer, got '" + text + "'"};
    return v;
}

std::vector<std::string> split_commas(const std::string& text) {
    std::vector<std::string> parts;
    std::stringstream in(text);
    std::string item;
    while (std::getline(in, item, ',')) parts.push_back(item);
    if (!text.empty() && text.back() == ',') parts.push_back("");
    return parts;
}

void check_range(const Param& p, double v) {
    if (p.min_value && v < *p.min_value) {
        std::ostringstream why;
        why << "expected a value >= " << *p.min_value << ", got " << v;
        throw BadValue{why.str()};
    }
    if (p.max_value && v > *p.max_value) {
        std::ostringstream why;
        why << "expected a value <= " << *p.max_value << ", got " << v;
        throw BadValue{why.str()};
    }
}

void check_count(const Param& p, std::size_t n) {
    if (p.counts.empty() || std::find(p.counts.begin(), p.counts.end(), n) != p.counts.end()) return;
    throw BadValue{"expected " + counts_text(p.counts) + " values, got " + std::to_string(n)};
}

double json_number(const json& j) {
    if (!j.is_number()) throw BadValue{"expected a number"};
    return j.get<double>();
}

int json_int(const json& j) {
    if (!j.is_number_integer()) throw BadValue{"expected an integer"};
    // get<int>() would wrap 4294967299 to 3: range-check in 64 bits first.
    const bool fits = j.is_number_unsigned() ? j.get<std::uint64_t>() <= std::uint64_t(std::numeric_limits<int>::max())
                                             : j.get<std::int64_t>() >= std::numeric_limits<int>::min() &&
                                                   j.get<std::int64_t>() <= std::numeric_limits<int>::max();
    if (!fits) throw BadValue{"expected an integer, got " + j.dump() + " (out of range)"};
    return j.get<int>();
}

// Per-type parsing; lists accept "1,2,3" on the command line and [1,2,3] or
// a single number in JSON.
template <class T>
struct Traits;

template <>
struct Traits<bool> {
    static bool from_text(const Param&, const std::string& t) {
        if (t == "true" || t == "1" || t.empty()) return true;
        if (t == "false" || t == "0") return false;
        throw BadValue{"expected true or false, got '" + t + "'"};
    }
    static bool from_json(const Param&, const json& j) {
        if (!j.is_boolean()) throw BadValue{"expected true or false"};
        return j.get<bool>();
    }
    static json to_json(bool v) { return v; }
};

template <>
struct Traits<int> {
    static int from_text(const Param& p, const std::string& t) {
        const int v = parse_int(t);
        check_range(p, v);
        return v;
    }
    static int from_json(const Param& p, const json& j) {
        const int v = json_int(j);
        check_range(p, v);
        return v;
    }
    static json to_json(int v) { return v; }
};

template <>
struct Traits<OptionalLevel> {
    static OptionalLevel from_text(const Param& p, const std::string& t) {
        if (t.empty() || t == "true") return {true, parse_int(p.implicit_value)};
        if (t == "false") return {false, parse_int(p.implicit_value)};
        int v = 0;
        try {
            v = parse_int(t);
        } catch (const BadValue&) {
            // "--compress input.nrrd": the flag took the next word as its level.
            throw BadValue{"expected a level, got '" + t + "' (give a level as --" + p.name + "=LEVEL, or put --" + p.name +
                           " after the positional arguments)"};
        }
        check_range(p, v);
        return {true, v};
    }
    static OptionalLevel from_json(const Param& p, const json& j) {
        if (j.is_boolean()) return {j.get<bool>(), parse_int(p.implicit_value)};
        if (!j.is_number_integer()) throw BadValue{"expected true, false or a level"};
        const int v = json_int(j);
        check_range(p, v);
        return {true, v};
    }
    static json to_json(const OptionalLevel& v) { return v.on ? json(v.level) : json(false); }
};

template <>
struct Traits<double> {
    static double from_text(const Param& p, const std::string& t) {
        const double v = parse_double(t);
        check_range(p, v);
        return v;
    }
    static double from_json(const Param& p, const json& j) {
        const double v = json_number(j);
        check_range(p, v);
        return v;
    }
    static json to_json(double v) { return v; }
};

template <>
struct Traits<std::string> {
    static std::string checked(const Param& p, std::string v) {
        if (!p.choices.empty() && std::find(p.choices.begin(), p.choices.end(), v) == p.choices.end())
            throw BadValue{"expected one of " + join(p.choices, ", ") + ", got '" + v + "'"};
        return v;
    }
    static std::string from_text(const Param& p, const std::string& t) { return checked(p, t); }
    static std::string from_json(const Param& p, const json& j) {
        if (!j.is_string()) throw BadValue{p.choices.empty() ? "expected a string" : "expected one of " + join(p.choices, ", ")};
        return checked(p, j.get<std::string>());
    }
    static json to_json(const std::string& v) { return v; }
};

template <class E>
struct ListTraits {
    static std::vector<E> from_text(const Param& p, const std::string& t) {
        std::vector<E> values;
        for (const auto& part : split_commas(t)) values.push_back(Traits<E>::from_text(p, part));
        check_count(p, values.size());
        return values;
    }
    static std::vector<E> from_json(const Param& p, const json& j) {
        const json items = j.is_array() ? j : json::array({j});
        bool shape_ok = p.counts.empty() || std::find(p.counts.begin(), p.counts.end(), items.size()) != p.counts.end();
        for (const auto& item : items) shape_ok = shape_ok && (std::is_same_v<E, int> ? item.is_number_integer() : item.is_number());
        if (!shape_ok) throw BadValue{"expected " + shapes_text(p)};
        std::vector<E> values;
        for (const auto& item : items) values.push_back(Traits<E>::from_json(p, item));
        return values;
    }
    // "a number or 3 numbers": users write either form in JSON.
    static std::string shapes_text(const Param& p) {
        const bool ints = std::is_same_v<E, int>;
        const std::string noun = ints ? "an integer" : "a number";
        if (p.counts.empty()) return noun + " or a list of them";
        std::vector<std::string> shapes;
        for (auto c : p.counts) shapes.push_back(c == 1 ? noun : std::to_string(c) + (ints ? " integers" : " numbers"));
        return join(shapes, " or ");
    }
    static json to_json(const std::vector<E>& v) { return v; }
};
template <>
struct Traits<std::vector<double>> : ListTraits<double> {};
template <>
struct Traits<std::vector<int>> : ListTraits<int> {};

template <class E>
struct Traits<std::optional<E>> {
    static std::optional<E> from_text(const Param& p, const std::string& t) { return Traits<E>::from_text(p, t); }
    static std::optional<E> from_json(const Param& p, const json& j) {
        if (j.is_null()) return std::nullopt;
        return Traits<E>::from_json(p, j);
    }
    static json to_json(const std::optional<E>& v) { return v ? Traits<E>::to_json(*v) : json(nullptr); }
};

std::string default_text_of(const json& j) {
    if (j.is_null()) return {};
    if (j.is_string()) return j.get<std::string>();
    if (j.is_array()) {
        std::string out;
        for (const auto& item : j) out += (out.empty() ? "" : ",") + item.dump();
        return out;
    }
    return j.dump();
}

}  // namespace

Param& Param::one_of(std::vector<std::string> allowed) {
    choices = std::move(allowed);
    if (value_name.empty() || value_name == "TEXT") value_name = join(choices, "|");
    return *this;
}
Param& Param::list_of(std::vector<std::size_t> allowed_counts) {
    counts = std::move(allowed_counts);
    return *this;
}
Param& Param::at_least(double v) {
    min_value = v;
    return *this;
}
Param& Param::at_most(double v) {
    max_value = v;
    return *this;
}
Param& Param::as(ParamRole r) {
    role = r;
    return *this;
}
Param& Param::must() {
    required = true;
    return *this;
}
Param& Param::named(std::string v) {
    value_name = std::move(v);
    return *this;
}

template <class T>
Param& ParamTable::add(std::string name, T& field, std::string help) {
    params_.push_back(Param{});
    Param& p = params_.back();
    p.name = std::move(name);
    p.help = std::move(help);
    p.is_flag = std::is_same_v<T, bool>;
    if constexpr (std::is_same_v<T, OptionalLevel>) p.implicit_value = std::to_string(field.level);
    if constexpr (std::is_same_v<T, int> || std::is_same_v<T, std::optional<int>>) p.value_name = "INT";
    else if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::optional<double>>) p.value_name = "NUMBER";
    else if constexpr (std::is_same_v<T, std::vector<double>>) p.value_name = "N[,N...]";
    else if constexpr (std::is_same_v<T, std::vector<int>>) p.value_name = "INT[,INT...]";
    else if constexpr (std::is_same_v<T, OptionalLevel>) p.value_name = "[=LEVEL]";
    else if constexpr (!std::is_same_v<T, bool>) p.value_name = "TEXT";
    p.default_text = p.is_flag || !p.implicit_value.empty() ? std::string() : default_text_of(Traits<T>::to_json(field));
    if constexpr (std::is_same_v<T, bool>) p.json_type = "boolean";
    else if constexpr (std::is_same_v<T, OptionalLevel>) p.json_type = "boolean-or-integer";
    else if constexpr (std::is_same_v<T, int> || std::is_same_v<T, std::optional<int>>) p.json_type = "integer";
    else if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::optional<double>>) p.json_type = "number";
    else if constexpr (std::is_same_v<T, std::vector<double>>) p.json_type = "number-list";
    else if constexpr (std::is_same_v<T, std::vector<int>>) p.json_type = "integer-list";
    else p.json_type = "string";
    T* target = &field;
    p.set_from_text = [target](Param& self, const std::string& text) {
        try {
            *target = Traits<T>::from_text(self, text);
        } catch (const BadValue& bad) {
            throw UsageError((self.role == ParamRole::positional ? "" : "--") + self.name + ": " + bad.why);
        }
        self.was_set = true;
    };
    p.set_from_json = [target](Param& self, const json& j) {
        *target = Traits<T>::from_json(self, j);
        self.was_set = true;
    };
    p.value_json = [target] { return Traits<T>::to_json(*target); };
    return p;
}

template Param& ParamTable::add(std::string, bool&, std::string);
template Param& ParamTable::add(std::string, OptionalLevel&, std::string);
template Param& ParamTable::add(std::string, int&, std::string);
template Param& ParamTable::add(std::string, double&, std::string);
template Param& ParamTable::add(std::string, std::string&, std::string);
template Param& ParamTable::add(std::string, std::vector<double>&, std::string);
template Param& ParamTable::add(std::string, std::vector<int>&, std::string);
template Param& ParamTable::add(std::string, std::optional<int>&, std::string);
template Param& ParamTable::add(std::string, std::optional<double>&, std::string);
template Param& ParamTable::add(std::string, std::optional<std::string>&, std::string);

void ParamTable::append(const ParamTable& other) {
    for (const auto& p : other.params_) params_.push_back(p);
}

const Param* ParamTable::find(const std::string& name) const {
    for (const auto& p : params_)
        if (p.name == name) return &p;
    return nullptr;
}

Param* ParamTable::find(const std::string& name) {
    return const_cast<Param*>(std::as_const(*this).find(name));
}

bool ParamTable::was_set(const std::string& name) const {
    const Param* p = find(name);
    return p && p->was_set;
}

void ParamTable::apply_json(const json& object, const std::string& path) {
    if (!object.is_object()) throw UsageError(path + ": expected an object of parameters");
    for (const auto& [key, value] : object.items()) {
        Param* p = find(key);
        if (!p || p->role == ParamRole::input || p->role == ParamRole::output)
            throw UsageError(path + "." + key + ": unknown parameter");
        try {
            p->set_from_json(*p, value);
        } catch (const BadValue& bad) {
            throw UsageError(path + "." + key + ": " + bad.why);
        }
    }
}

json ParamTable::values_json() const {
    json out = json::object();
    for (const auto& p : params_)
        if (p.role == ParamRole::option || p.role == ParamRole::positional) out[p.name] = p.value_json();
    return out;
}

void ParamTable::check_required() const {
    for (const auto& p : params_)
        if (p.required && !p.was_set) {
            const bool dashed = p.role == ParamRole::option || p.role == ParamRole::output;
            throw UsageError((dashed ? "--" : "") + p.name + ": required");
        }
}

}  // namespace fovea::cli
