// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/volume_outputs.hpp"

#include "tools/volume_io/deflate_codec.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea::io {

LoadedVolume read_input(ToolContext& ctx, const std::string& path) {
    LoadedVolume loaded = [&] {
        auto stage = ctx.stage("read");
        return read_volume(path, 0.0, ctx.threads());
    }();
    for (const std::string& w : loaded.info.warnings) ctx.warn(path + ": " + w);
    ctx.record_input(path, loaded.volume.geometry, loaded.info.geometry_source);
    return loaded;
}

void add_volume_output_params(cli::ParamTable& table, VolumeOutputOptions& options, bool keep_input_type) {
    std::vector<std::string> names = writable_pixel_type_names();
    if (keep_input_type) names.insert(names.begin(), "input");
    table.add("type", options.type,
              keep_input_type ? "Output pixel type: input keeps the input's; integer types are rounded and clamped (with a warning)"
                              : "Output pixel type; integer types are rounded and clamped (with a warning)")
        .one_of(names);
    table.add("compress", options.compress,
              "Compress volume outputs (gzip NRRD, zlib MetaImage; .nii.gz always is) on every thread; LEVEL 0 to 3, 1 "
              "when not given: the fastest within 10 % of zlib's default size, 3 the smallest")
        .at_least(deflate::min_level)
        .at_most(deflate::max_level);
}

std::string resolve_input_type(ToolContext& ctx, const std::string& type, PixelType input, const std::string& input_path) {
    if (type != "input") return type;
    if (input == PixelType::int64 || input == PixelType::uint64) {
        ctx.warn(input_path + ": " + pixel_type_name(input) + " cannot be written; writing double (--type to choose)");
        return "double";
    }
    return pixel_type_name(input);
}

void write_volume_output(ToolContext& ctx, const Volume& volume, const std::string& path, const VolumeOutputOptions& options) {
    const WriteOptions write_options{parse_pixel_type(options.type), options.compress.on, options.compress.level, ctx.threads()};
    const WriteResult result = write_volume(volume, path, write_options, ctx.provenance());
    if (result.clamped > 0)
        ctx.warn(path + ": " + std::to_string(result.clamped) + " of " + std::to_string(volume.samples.size()) +
                 " samples were outside the " + options.type + " range (or NaN) and were clamped");
    ctx.record_output(path, volume.geometry);
}

}  // namespace fovea::io
