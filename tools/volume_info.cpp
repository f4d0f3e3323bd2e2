// SPDX-License-Identifier: GPL-3.0-or-later
// volume-info: what a volume file holds (like c3d -info, unu head, mrinfo).
#include <cmath>
#include <cstdio>
#include <limits>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/memory_budget.hpp"
#include "tools/common/nan_policy.hpp"
#include "tools/common/tool.hpp"
#include "tools/volume_io/vector_volume_io.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace {

struct Options {
    std::string input;
    bool json = false;
    bool header_only = false;
    std::string max_memory;
    std::string nan = "propagate";  // counted in the range line; error refuses, zero counts them as 0
};

std::string triple(const fovea::Vec3& v) {
    std::ostringstream out;
    out.precision(9);
    out << v[0] << " " << v[1] << " " << v[2];
    return out.str();
}

// A DICOM folder: its series, one per line (or in the JSON); true when there are several and --series chose
// none, so that the listing is the whole answer.
bool list_dicom_series(const Options& opt) {
    using namespace fovea;
    std::error_code ec;
    if (files::is_stdio(opt.input) || !std::filesystem::is_directory(opt.input, ec)) return false;
    const std::vector<std::string> lines = io::dicom_series_lines(opt.input);
    const bool only_list = lines.size() > 1 && dicom_series_choice().empty();
    if (opt.json && only_list) {
        std::cout << nlohmann::json{{"file", opt.input}, {"format", "DICOM"}, {"series", lines}}.dump(2) << "\n";
    } else if (!opt.json) {
        std::cout << "series:      " << lines.size() << " in the folder" << (only_list ? " (choose one with --series UID)" : "") << "\n";
        for (const std::string& l : lines) std::cout << "  " << l << "\n";
    }
    return only_list;
}

void run(fovea::ToolContext& ctx, const Options& opt) {
    using namespace fovea;
    if (list_dicom_series(opt)) return;
    io::VolumeFileInfo info;
    std::optional<ValueRange> range;
    {
        auto stage = ctx.stage("read");
        const bool file = !files::is_stdio(opt.input);
        if (opt.header_only || file) info = io::read_volume_info(opt.input, file);
        if (opt.header_only) {
        } else if (info.components == 3) {
            const double budget = opt.max_memory.empty() ? physical_memory_bytes() : parse_memory_size(opt.max_memory, "--max-memory");
            if (3.0 * double(info.geometry.voxel_count()) * sizeof(float) > budget)
                throw InputError(opt.input, "the header declares " + mib_text(3.0 * double(info.geometry.voxel_count()) * sizeof(float)) +
                                                " of vectors (as float), more than --max-memory " + mib_text(budget));
            const io::VectorVolume vectors = io::read_vector_volume(opt.input);
            range = value_range(vectors.components.data(), vectors.components.size());
        } else {
            const double budget = opt.max_memory.empty() ? 0.0 : parse_memory_size(opt.max_memory, "--max-memory");
            io::LoadedVolume loaded = io::read_volume(opt.input, budget);
            apply_nan_policy(ctx, loaded.volume, opt.input, opt.nan);
            info = loaded.info;
            range = value_range(loaded.volume);
        }
    }
    const Geometry& g = info.geometry;
    for (const std::string& w : info.warnings) ctx.warn(opt.input + ": " + w);
    ctx.record_input(opt.input, g, info.geometry_source);
    if (opt.json) {
        nlohmann::json j = geometry_json(g);
        j["file"] = opt.input;
        j["format"] = info.format;
        j["dimension"] = info.dimension;
        j["pixel_type"] = io::pixel_type_name(info.pixel_type);
        j["components"] = info.components;
        if (!info.geometry_source.empty()) j["geometry_source"] = info.geometry_source;
        j["metadata"] = info.metadata;
        if (range) j["range"] = {{"min", range->min}, {"max", range->max}, {"non_finite", range->non_finite}};
        std::cout << j.dump(2) << "\n";
        return;
    }
    std::cout << "file:        " << opt.input << "\n"
              << "format:      " << info.format << " (" << info.dimension << "-D)\n"
              << "pixel type:  " << io::pixel_type_name(info.pixel_type)
              << (info.components > 1 ? " x " + std::to_string(info.components) + " (a vector per voxel)" : std::string()) << "\n"
              << "size:        " << g.size[0] << " " << g.size[1] << " " << g.size[2] << "\n"
              << "spacing:     " << triple(g.spacing) << "\n"
              << "origin:      " << triple(g.origin) << "\n"
              << "direction:   " << triple(column(g.direction, 0)) << " | " << triple(column(g.direction, 1))
              << " | " << triple(column(g.direction, 2)) << "  (columns: axis directions)\n";
    if (!info.geometry_source.empty())
        std::cout << "grid from:   " << info.geometry_source << (info.format == "NIfTI" ? " (NIfTI, turned into LPS)" : "") << "\n";
    if (range) {
        std::cout << "range:       " << range->min << " .. " << range->max << (info.components > 1 ? " (over all components)" : "");
        if (range->non_finite) std::cout << "  (" << range->non_finite << " NaN/Inf samples)";
        std::cout << "\n";
    }
    std::cout << "metadata:    " << (info.metadata.empty() ? "(none)" : "") << "\n";
    for (const auto& [key, value] : info.metadata) std::cout << "  " << key << " = " << value << "\n";
}

}  // namespace

int main(int argc, char** argv) {
    Options opt;
    fovea::cli::ParamTable params;
    params.add("input", opt.input, "Volume file (.nrrd .nhdr .mha .mhd .nii .nii.gz), a DICOM series folder, or - for stdin").as(fovea::cli::ParamRole::input).must();
    params.add("json", opt.json, "Print JSON instead of text");
    params.add("header-only", opt.header_only, "Read the header only (no value range)");
    params.add("max-memory", opt.max_memory, "Refuse a volume whose samples (as float) exceed this [default: physical memory]")
        .named("SIZE");
    fovea::add_nan_param(params, opt.nan);
    const fovea::ToolInfo info{"fovea-volume-info", "Print a volume's size, spacing, origin, direction, pixel type, value range and metadata", "", false};
    return fovea::run_tool(argc, argv, info, params, [&](fovea::ToolContext& ctx) { run(ctx, opt); });
}
