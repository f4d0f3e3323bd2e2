// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// The volume-output options every tool writing volumes shares (--type,
// --compress), and the write that reports clamping and geometry.
#include <string>

#include "libresample/volume.hpp"
#include "tools/common/params.hpp"
#include "tools/common/tool.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea::io {

struct VolumeOutputOptions {
    std::string type = "float";
    cli::OptionalLevel compress{false, 1};  // deflate_codec.hpp's default level
};

// Reads a tool's input as the "read" stage and records its geometry in the report.
LoadedVolume read_input(ToolContext& ctx, const std::string& path);

// keep_input_type: --type also takes "input" (the input file's pixel type, the default of a converter;
// options.type must then start as "input" and be resolved with resolve_input_type before the write).
void add_volume_output_params(cli::ParamTable& table, VolumeOutputOptions& options, bool keep_input_type = false);
// "input" -> the name of the input's pixel type when it is writable; 64-bit integers (not writable) -> "double"
// and a warning. Any other name is returned as it is.
std::string resolve_input_type(ToolContext& ctx, const std::string& type, PixelType input, const std::string& input_path);

// Writes atomically, warns with the count of clamped samples, records the output in the report.
void write_volume_output(ToolContext& ctx, const Volume& volume, const std::string& path, const VolumeOutputOptions& options);

}  // namespace fovea::io
