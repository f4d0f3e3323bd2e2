// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// One declaration of a tool's parameters (docs/methods.md 3) serves its CLI flags
// (keys --name), its JSON pipeline step (keys "name"), its --help and its
// --report. A ParamTable binds names to fields of the tool's own options
// struct; parsing from text or JSON writes straight into those fields.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace fovea::cli {

enum class ParamRole { option, positional, input, output };

// A flag that may carry a level ("--compress" or "--compress=3"; in JSON false, true or a level). Given alone
// it takes the level the field held when it was added to a table.
struct OptionalLevel {
    bool on = false;
    int level = 0;
};

struct Param {
    std::string name;  // long option without dashes; JSON key
    std::string help;
    std::string value_name;  // shown in help, e.g. "X,Y,Z"
    ParamRole role = ParamRole::option;
    bool is_flag = false;
    bool required = false;
    std::vector<std::string> choices;  // allowed text values, if any
    std::vector<std::size_t> counts;   // allowed list lengths, if a list
    std::optional<double> min_value, max_value;
    bool was_set = false;

    // Filled by ParamTable::add for the bound field's type.
    // Both set the bound field and mark the Param as set; they capture only
    // the field, so a Param can be copied into another table.
    std::function<void(Param& self, const std::string&)> set_from_text;
    std::function<void(Param& self, const nlohmann::json&)> set_from_json;
    std::function<nlohmann::json()> value_json;
    std::string default_text;
    // OptionalLevel only: the level taken when the flag comes without one.
    std::string implicit_value;
    // The JSON Schema type of the bound field: "boolean", "integer", "number",
    // "string", "number-list" or "integer-list" (a list also accepts one value).
    std::string json_type;

    // Builder-style refinements, used right after ParamTable::add.
    Param& one_of(std::vector<std::string> allowed);
    Param& list_of(std::vector<std::size_t> allowed_counts);
    Param& at_least(double v);
    Param& at_most(double v);
    Param& as(ParamRole r);
    Param& must();
    Param& named(std::string value_name_in_help);
};

class ParamTable {
public:
    // Supported field types: bool (a flag), OptionalLevel, int, double, std::string,
    // std::vector<double>, std::vector<int>, std::optional of int/double/string.
    template <class T>
    Param& add(std::string name, T& field, std::string help);

    void append(const ParamTable& other);
    const std::vector<Param>& params() const { return params_; }
    std::vector<Param>& params() { return params_; }
    const Param* find(const std::string& name) const;
    bool was_set(const std::string& name) const;

    // Applies a JSON object of step parameters; errors name the JSON path
    // ("steps[1].params.spacing: expected a number or 3 numbers").
    void apply_json(const nlohmann::json& object, const std::string& path);
    Param* find(const std::string& name);
    // The parameters as used, for --report and --dry-run.
    nlohmann::json values_json() const;
    // Throws UsageError for required parameters that were not given.
    void check_required() const;

private:
    std::vector<Param> params_;
};

}  // namespace fovea::cli
