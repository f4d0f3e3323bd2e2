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

void add_volume_output_params(cli::ParamTable& table, VolumeOutputOptions& options);

// Writes atomically, warns with the count of clamped samples, records the output in the report.
void write_volume_output(ToolContext& ctx, const Volume& volume, const std::string& path, const VolumeOutputOptions& options);

}  // namespace fovea::io
