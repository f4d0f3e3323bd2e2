// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipelines/pipeline_spec.hpp"

#include <glob.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "pipelines/step_registry.hpp"
#include "tools/common/errors.hpp"

namespace fovea::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string in_quotes(const std::string& s) { return "'" + s + "'"; }

std::string join(const std::vector<std::string>& items, const std::string& separator) {
    std::string out;
    for (const auto& item : items) out += (out.empty() ? "" : separator) + item;
    return out;
}

bool has_wildcard(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }

std::vector<std::string> expand_glob(const std::string& pattern) {
    glob_t g{};
    std::vector<std::string> out;
    if (::glob(pattern.c_str(), 0, nullptr, &g) == 0)
        for (std::size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
    globfree(&g);
    std::sort(out.begin(), out.end());
    return out;
}

// ct.nrrd -> ct, brain.nii.gz -> brain, scan.nhdr -> scan
std::string stem_of(const std::string& path) {
    std::string name = fs::path(path).filename().string();
    for (const char* ext : {".gz", ".nrrd", ".nhdr", ".mha", ".mhd", ".nii"}) {
        const std::string e = ext;
        if (name.size() > e.size() && name.compare(name.size() - e.size(), e.size(), e) == 0) name.resize(name.size() - e.size());
    }
    return name;
}

json substitute_json(const json& j, const std::map<std::string, std::string>& values, const std::string& path) {
    if (j.is_string()) return substitute(j.get<std::string>(), values, path);
    if (j.is_array()) {
        json out = json::array();
        for (std::size_t i = 0; i < j.size(); ++i) out.push_back(substitute_json(j[i], values, path + "[" + std::to_string(i) + "]"));
        return out;
    }
    if (j.is_object()) {
        json out = json::object();
        for (const auto& [k, v] : j.items()) out[k] = substitute_json(v, values, path + "." + k);
        return out;
    }
    return j;
}

// Applies a step's JSON parameters to its tool's table, with a clearer word
// for the two parameters the pipeline itself provides.
void apply_params(Step& step, const json& params, const std::string& path) {
    if (!params.is_object()) throw UsageError(path + ": expected an object of parameters");
    for (const auto& [key, value] : params.items()) {
        const cli::Param* p = step.params().find(key);
        if (p && p->role == cli::ParamRole::input) throw UsageError(path + "." + key + ": set by the step's \"from\"");
        if (p && p->role == cli::ParamRole::output) throw UsageError(path + "." + key + ": set by the step's \"save\"");
        if (!p) throw UsageError(path + "." + key + ": unknown parameter of " + step.info().name);
    }
    step.params().apply_json(params, path);
}

void check_keys(const json& object, const std::set<std::string>& allowed, const std::string& path) {
    for (const auto& [key, value] : object.items())
        if (!allowed.count(key)) {
            std::vector<std::string> names(allowed.begin(), allowed.end());
            throw UsageError((path.empty() ? "" : path + ".") + key + ": unknown key (expected one of " + join(names, ", ") + ")");
        }
}

std::string string_at(const json& object, const std::string& key, const std::string& path, const std::string& fallback) {
    if (!object.contains(key)) return fallback;
    if (!object[key].is_string()) throw UsageError(path + key + ": expected a string");
    return object[key].get<std::string>();
}

struct SetOverride {
    std::string step, param, text, shown;
};

std::vector<SetOverride> parse_sets(const std::vector<std::string>& sets) {
    std::vector<SetOverride> out;
    for (const auto& s : sets) {
        const auto eq = s.find('=');
        if (eq == std::string::npos || eq == 0) throw UsageError("--set " + s + ": expected STEP.PARAM=VALUE");
        const std::string key = s.substr(0, eq);
        const auto dot = key.find('.');
        SetOverride o{dot == std::string::npos ? std::string() : key.substr(0, dot), dot == std::string::npos ? key : key.substr(dot + 1),
                      s.substr(eq + 1), "--set " + key};
        if (o.param.empty()) throw UsageError(o.shown + ": expected STEP.PARAM=VALUE");
        if (o.step.empty() && o.param != "output_dir") throw UsageError(o.shown + ": expected STEP.PARAM=VALUE, vars.NAME=VALUE or output_dir=DIR");
        out.push_back(std::move(o));
    }
    return out;
}

// "scans/ct1/" -> "ct1", "." -> the current folder's name.
std::string folder_stem(const std::string& path) {
    fs::path p = fs::absolute(fs::path(path)).lexically_normal();
    if (p.filename().empty()) p = p.parent_path();
    return p.filename().string();
}

InputSource file_input(const std::string& path, const std::string& json_path) {
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    // type none: stat failed otherwise than "not found" (a folder the user may not enter, a loop of links).
    if (status.type() == fs::file_type::none) throw UsageError(json_path + ": " + path + ": cannot be reached: " + ec.message());
    if (!fs::exists(status)) throw UsageError(json_path + ": " + path + ": no such file");
    // A folder is a DICOM series (tools/volume_io/dicom_series.hpp); its stem is the folder's name.
    if (fs::is_directory(path, ec)) return {path, json(), folder_stem(path), path};
    if (!fs::is_regular_file(path, ec)) throw UsageError(json_path + ": " + path + ": not a regular file or a DICOM folder");
    return {path, json(), stem_of(path), path};
}

std::vector<InputSource> parse_inputs(const json& inputs, const std::string& path) {
    const json list = inputs.is_array() ? inputs : json::array({inputs});
    if (list.empty()) throw UsageError(path + ": expected at least one input");
    std::vector<InputSource> out;
    for (std::size_t i = 0; i < list.size(); ++i) {
        const std::string at = inputs.is_array() ? path + "[" + std::to_string(i) + "]" : path;
        const json& entry = list[i];
        if (entry.is_string()) {
            const std::string text = entry.get<std::string>();
            std::error_code ec;
            // An existing file is taken as named, even with [ * ? in its name.
            if (!has_wildcard(text) || fs::exists(text, ec)) {
                out.push_back(file_input(text, at));
                continue;
            }
            const auto matches = expand_glob(text);
            if (matches.empty()) throw UsageError(at + ": " + in_quotes(text) + " matches no file");
            for (const auto& m : matches) out.push_back(file_input(m, at));
        } else if (entry.is_object() && entry.contains("phantom")) {
            check_keys(entry, {"phantom"}, at);
            InputSource in{"", entry["phantom"], "", ""};
            const auto phantom = bind_phantom(in, at + ".phantom");
            const std::string object = phantom->params().find("object")->value_json().get<std::string>();
            in.stem = "phantom-" + object;
            in.label = "phantom " + object;
            out.push_back(std::move(in));
        } else {
            throw UsageError(at + ": expected a file path, a glob pattern or {\"phantom\": {...}}");
        }
    }
    return out;
}

}  // namespace

std::string hash_text(const std::string& text) {
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
    char out[17];
    std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
    return out;
}

std::string substitute(const std::string& text, const std::map<std::string, std::string>& values, const std::string& json_path) {
    std::string out;
    for (std::size_t i = 0; i < text.size();) {
        if (text[i] != '{') {
            out += text[i++];
            continue;
        }
        const auto close = text.find('}', i);
        if (close == std::string::npos) throw UsageError(json_path + ": unclosed '{' in " + in_quotes(text));
        const std::string name = text.substr(i + 1, close - i - 1);
        const auto it = values.find(name);
        if (it == values.end()) {
            std::vector<std::string> known;
            for (const auto& [k, v] : values) known.push_back("{" + k + "}");
            throw UsageError(json_path + ": unknown placeholder {" + name + "} (known: " + join(known, " ") + ")");
        }
        out += it->second;
        i = close + 1;
    }
    return out;
}

std::map<std::string, std::string> placeholder_values(const PipelineSpec& spec, const InputSource& input) {
    std::map<std::string, std::string> values;
    const std::string spec_dir = spec.spec_dir.empty() ? fs::current_path().string() : spec.spec_dir;
    // A var may name data shipped beside the spec ("{spec_dir}/data/x.tfm"), so the spec runs from any folder.
    for (const auto& [k, v] : spec.vars) values[k] = substitute(v, {{"spec_dir", spec_dir}}, "vars." + k);
    values["spec_dir"] = spec_dir;
    values["stem"] = input.stem;
    values["pipeline"] = spec.name;
    values["out"] = spec.output_dir;
    return values;
}

std::unique_ptr<Step> bind_phantom(const InputSource& input, const std::string& json_path) {
    auto step = make_step("phantom");
    apply_params(*step, input.phantom, json_path);
    if (!step->params().was_set("object")) throw UsageError(json_path + ".object: required (head, marschner-lobb or cosines)");
    step->check("", {});
    return step;
}

std::vector<BoundStep> bind_steps(const PipelineSpec& spec, const InputSource& input) {
    const auto values = placeholder_values(spec, input);
    std::vector<BoundStep> out;
    for (std::size_t i = 0; i < spec.steps.size(); ++i) {
        const StepSpec& s = spec.steps[i];
        const std::string at = "steps[" + std::to_string(i) + "]";
        BoundStep b{make_step(s.tool), {}};
        apply_params(*b.step, substitute_json(s.params, values, at + ".params"), at + ".params");
        if (!s.save.empty()) {
            // {out} in a save pattern is the output folder itself.
            auto save_values = values;
            save_values["out"] = ".";
            const fs::path relative = fs::path(substitute(s.save, save_values, at + ".save")).lexically_normal();
            const bool escapes = relative.empty() || relative.is_absolute() || *relative.begin() == ".." || relative.filename().empty();
            if (escapes)
                throw UsageError(at + ".save: " + in_quotes(relative.string()) + " for " + input.label +
                                 " is not a file path inside output_dir (no absolute paths, no .., no empty names)");
            b.save_path = (fs::path(spec.output_dir) / relative).lexically_normal().string();
        }
        out.push_back(std::move(b));
    }
    return out;
}

PipelineSpec load_spec(const std::string& file, const Overrides& overrides) {
    std::error_code ec;
    if (fs::is_directory(file, ec)) throw UsageError(file + ": is a folder, not a pipeline spec");
    std::ifstream in(file, std::ios::binary);
    if (!in) throw UsageError(file + ": cannot open the pipeline spec");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string shown = overrides.shown_file.empty() ? file : overrides.shown_file;
    json spec;
    try {
        spec = json::parse(text);
    } catch (const json::exception& e) {
        std::string why = e.what();
        if (const auto colon = why.find(": "); colon != std::string::npos) why = why.substr(colon + 2);
        throw UsageError(shown + ": not valid JSON: " + why);
    }
    PipelineSpec p = parse_spec(spec, shown, overrides);
    p.source_text = text;
    p.spec_dir = overrides.spec_dir.empty() ? fs::absolute(file).parent_path().lexically_normal().string() : overrides.spec_dir;
    return p;
}

PipelineSpec parse_spec(const json& spec, const std::string& file, const Overrides& overrides) {
    if (!spec.is_object()) throw UsageError(file + ": expected a JSON object (see pipelines/README.md)");
    check_keys(spec, {"$schema", "pipeline", "description", "inputs", "output_dir", "vars", "steps"}, "");
    PipelineSpec p;
    p.file = file;
    p.name = string_at(spec, "pipeline", "", fs::path(file).stem().string());
    p.description = string_at(spec, "description", "", "");
    p.output_dir = string_at(spec, "output_dir", "", ".");
    if (spec.contains("vars")) {
        if (!spec["vars"].is_object()) throw UsageError("vars: expected an object of strings");
        for (const auto& [k, v] : spec["vars"].items()) {
            if (!v.is_string()) throw UsageError("vars." + k + ": expected a string");
            if (k == "stem" || k == "out" || k == "pipeline" || k == "spec_dir") throw UsageError("vars." + k + ": {" + k + "} is a built-in placeholder; choose another name");
            p.vars[k] = v.get<std::string>();
        }
    }
    const std::vector<SetOverride> sets = parse_sets(overrides.sets);
    for (const auto& o : sets) {
        if (o.step.empty()) p.output_dir = o.text;
        else if (o.step == "vars") p.vars[o.param] = o.text;
    }

    if (!spec.contains("steps") || !spec["steps"].is_array() || spec["steps"].empty())
        throw UsageError("steps: expected a non-empty array of steps");
    std::vector<std::string> names{"input"};
    for (std::size_t i = 0; i < spec["steps"].size(); ++i) {
        const std::string at = "steps[" + std::to_string(i) + "]";
        const json& s = spec["steps"][i];
        if (!s.is_object()) throw UsageError(at + ": expected an object with \"tool\"");
        check_keys(s, {"name", "tool", "from", "params", "save", "description"}, at);
        StepSpec step;
        if (!s.contains("tool") || !s["tool"].is_string()) throw UsageError(at + ".tool: required (one of " + join(step_tools(), ", ") + ")");
        step.tool = s["tool"].get<std::string>();
        if (!make_step(step.tool) || step.tool == "phantom") {
            std::vector<std::string> tools;
            for (const auto& t : step_tools())
                if (t != "phantom") tools.push_back(t);
            throw UsageError(at + ".tool: " + (step.tool == "phantom" ? std::string("phantom makes inputs (see \"inputs\"), not steps")
                                                                      : "unknown tool " + in_quotes(step.tool)) +
                             " (step tools: " + join(tools, ", ") + ")");
        }
        step.name = string_at(s, "name", at + ".", step.tool);
        if (step.name.empty() || step.name == "vars" || step.name.find_first_of(".={}") != std::string::npos)
            throw UsageError(at + ".name: " + in_quotes(step.name) + " cannot be a step name (not empty, not \"vars\", no . = { })");
        if (std::find(names.begin(), names.end(), step.name) != names.end())
            throw UsageError(at + ".name: " + in_quotes(step.name) + " is already used; give each step its own \"name\"");
        step.from = string_at(s, "from", at + ".", names.back());
        const auto from = std::find(names.begin(), names.end(), step.from);
        if (from == names.end())
            throw UsageError(at + ".from: " + in_quotes(step.from) + " is not the input or an earlier step (" + join(names, ", ") + ")");
        step.from_slot = std::size_t(from - names.begin());
        step.params = s.contains("params") ? s["params"] : json::object();
        step.save = string_at(s, "save", at + ".", "");
        names.push_back(step.name);
        p.steps.push_back(std::move(step));
    }

    // --set STEP.PARAM=VALUE, in the tool's command-line syntax, becomes the JSON value it parses to.
    for (const auto& o : sets) {
        if (o.step.empty() || o.step == "vars") continue;
        auto it = std::find_if(p.steps.begin(), p.steps.end(), [&](const StepSpec& s) { return s.name == o.step; });
        if (it == p.steps.end()) throw UsageError(o.shown + ": no step named " + in_quotes(o.step) + " (steps: " + join({names.begin() + 1, names.end()}, ", ") + ")");
        if (o.param == "save") {
            it->save = o.text;
            continue;
        }
        auto step = make_step(it->tool);
        cli::Param* param = step->params().find(o.param);
        if (param && param->role == cli::ParamRole::input) throw UsageError(o.shown + ": set by the step's \"from\"");
        if (param && param->role == cli::ParamRole::output) throw UsageError(o.shown + ": set by the step's \"save\" (--set " + o.step + ".save=PATTERN)");
        if (!param) throw UsageError(o.shown + ": unknown parameter of " + it->tool);
        try {
            param->set_from_text(*param, o.text);
        } catch (const UsageError& e) {
            std::string why = e.what();
            if (const auto colon = why.find(": "); colon != std::string::npos) why = why.substr(colon + 2);
            throw UsageError(o.shown + ": " + why);
        }
        it->params[o.param] = param->value_json();
    }

    if (!overrides.inputs.empty()) {
        for (const auto& path : overrides.inputs) {
            const auto found = parse_inputs(json(path), "--input");
            p.inputs.insert(p.inputs.end(), found.begin(), found.end());
        }
    } else {
        if (!spec.contains("inputs")) throw UsageError("inputs: required (a file, a list, a glob, or {\"phantom\": {...}}), or give --input");
        p.inputs = parse_inputs(spec["inputs"], "inputs");
    }

    // Parameters against the tools' own declarations, with every input's placeholders.
    for (const auto& input : p.inputs) bind_steps(p, input);
    // No file may be written twice (by two inputs or two steps), and no output may be an input.
    auto key_of = [](const std::string& path) {
        std::error_code ec;
        const fs::path canonical = fs::weakly_canonical(path, ec);
        return (ec ? fs::absolute(path) : canonical).lexically_normal().string();
    };
    std::map<std::string, std::string> writer_of, input_of;
    for (const auto& input : p.inputs)
        if (!input.path.empty()) input_of[key_of(input.path)] = input.label;
    for (const auto& input : p.inputs) {
        const auto bound = bind_steps(p, input);
        for (std::size_t i = 0; i < bound.size(); ++i) {
            const std::string who = "steps[" + std::to_string(i) + "] (" + p.steps[i].name + ") for " + input.label;
            for (const auto& out : bound[i].step->planned_outputs(bound[i].save_path)) {
                const std::string key = key_of(out);
                if (const auto in = input_of.find(key); in != input_of.end())
                    throw UsageError(who + ": its output " + out + " is the input " + in->second);
                const auto [it, fresh] = writer_of.emplace(key, who);
                if (!fresh) throw UsageError(who + ": its output " + out + " is also written by " + it->second);
            }
        }
    }

    // The output folder is not hashed: the same computation written elsewhere is the same result.
    json hashed{{"pipeline", p.name}, {"vars", p.vars}, {"steps", json::array()}};
    for (const auto& s : p.steps)
        hashed["steps"].push_back({{"name", s.name}, {"tool", s.tool}, {"from", s.from}, {"params", s.params}, {"save", s.save}});
    p.hash = hash_text(hashed.dump());
    return p;
}

namespace {

json param_schema(const cli::Param& p) {
    json s;
    const auto number_type = p.json_type.rfind("integer", 0) == 0 ? "integer" : "number";
    if (p.json_type == "boolean") {
        s = {{"type", "boolean"}};
    } else if (p.json_type == "boolean-or-integer") {
        json level{{"type", "integer"}};
        if (p.min_value) level["minimum"] = *p.min_value;
        if (p.max_value) level["maximum"] = *p.max_value;
        s = {{"oneOf", json::array({json{{"type", "boolean"}}, level})}};
    } else if (p.json_type == "integer" || p.json_type == "number") {
        s = {{"type", number_type}};
        if (p.min_value) s["minimum"] = *p.min_value;
        if (p.max_value) s["maximum"] = *p.max_value;
    } else if (p.json_type == "string") {
        s = {{"type", "string"}};
        if (!p.choices.empty()) s["enum"] = p.choices;
    } else {
        json item{{"type", number_type}};
        if (p.min_value) item["minimum"] = *p.min_value;
        if (p.max_value) item["maximum"] = *p.max_value;
        json list{{"type", "array"}, {"items", item}};
        if (!p.counts.empty()) {
            list["minItems"] = *std::min_element(p.counts.begin(), p.counts.end());
            list["maxItems"] = *std::max_element(p.counts.begin(), p.counts.end());
        }
        s = {{"oneOf", json::array({item, list})}};
    }
    s["description"] = p.help;
    return s;
}

json params_schema(const Step& step) {
    json props = json::object();
    for (const auto& p : step.params().params())
        if (p.role != cli::ParamRole::input && p.role != cli::ParamRole::output) props[p.name] = param_schema(p);
    return {{"type", "object"}, {"additionalProperties", false}, {"properties", props}};
}

}  // namespace

json spec_schema() {
    json defs = json::object();
    json step_variants = json::array();
    for (const auto& tool : step_tools()) {
        const auto step = make_step(tool);
        defs["params." + tool] = params_schema(*step);
        if (tool == "phantom") continue;
        step_variants.push_back(
            {{"type", "object"},
             {"required", {"tool"}},
             {"additionalProperties", false},
             {"properties",
              {{"tool", {{"const", tool}, {"description", step->info().summary}}},
               {"name", {{"type", "string"}, {"description", "Step name for \"from\" and --set [default: the tool]"}}},
               {"from", {{"type", "string"}, {"description", "\"input\" or an earlier step's name [default: the previous step]"}}},
               {"params", {{"$ref", "#/$defs/params." + tool}}},
               {"save", {{"type", "string"}, {"description", "Output path pattern under output_dir ({stem}, {pipeline}, {out}, vars)"}}},
               {"description", {{"type", "string"}}}}}});
    }
    defs["input"] = {{"oneOf",
                      json::array({{{"type", "string"}, {"description", "A volume file, or a glob pattern (* ? [)"}},
                                   {{"type", "object"},
                                    {"required", {"phantom"}},
                                    {"additionalProperties", false},
                                    {"properties", {{"phantom", {{"$ref", "#/$defs/params.phantom"}}}}}}})}};
    return {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
            {"title", "fovea pipeline spec"},
            {"description", "Generated by `fovea-pipeline schema` from the tools' parameter declarations; see pipelines/README.md."},
            {"type", "object"},
            {"required", {"steps"}},
            {"additionalProperties", false},
            {"properties",
             {{"$schema", {{"type", "string"}}},
              {"pipeline", {{"type", "string"}, {"description", "Name, for {pipeline} and provenance [default: the file's stem]"}}},
              {"description", {{"type", "string"}}},
              {"inputs",
               {{"oneOf", json::array({{{"$ref", "#/$defs/input"}},
                                       {{"type", "array"}, {"minItems", 1}, {"items", {{"$ref", "#/$defs/input"}}}}})}}},
              {"output_dir", {{"type", "string"}, {"description", "Folder the save patterns are relative to [default: .]"}}},
              {"vars", {{"type", "object"}, {"additionalProperties", {{"type", "string"}}}}},
              {"steps", {{"type", "array"}, {"minItems", 1}, {"items", {{"oneOf", step_variants}}}}}}},
            {"$defs", defs}};
}

}  // namespace fovea::pipeline
