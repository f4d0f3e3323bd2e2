// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// 2-D image outputs (previews) through OpenImageIO (docs/methods.md 2): PNG and
// TIFF at 8 or 16 bits, EXR as float, with a window mapping intensities to
// display values. OpenImageIO stays behind this header.
#include <string>
#include <vector>

#include "tools/image_io/image_writer_plugin.hpp"

#include "libresample/volume.hpp"
#include "tools/common/params.hpp"

namespace fovea::io {

struct ImageOutputOptions {
    std::vector<double> window;  // LEVEL,WIDTH; empty = automatic percentile window
    bool invert = false;
    int bits = 8;  // PNG and TIFF
};

// Declares --window, --invert and --bits into a tool's parameter table.
void add_image_output_params(cli::ParamTable& table, ImageOutputOptions& options);


struct DisplayWindow {
    double low = 0.0, high = 1.0;  // intensities mapped to black and white
    bool automatic = false;
};

// Automatic windows span the 0.5th to 99.5th percentile of the finite samples,
// so a few outliers (metal in CT, ringing) do not wash out the image.
DisplayWindow choose_window(const Volume& image, const ImageOutputOptions& options);

// Writes a volume with nz == 1 (row j = 0 at the top); atomic. Returns the window used.
DisplayWindow write_image(const Volume& image, const std::string& path, const ImageOutputOptions& options);

}  // namespace fovea::io

#include "tools/common/tool.hpp"
#include "tools/volume_io/volume_outputs.hpp"

namespace fovea::io {

// A tool's 2-D result goes to an image (by extension) or to a volume file
// with its full geometry; the window used is recorded in the report.
void write_image_or_volume(ToolContext& ctx, const Volume& result, const std::string& path,
                           const VolumeOutputOptions& volume_options, const ImageOutputOptions& image_options);

// Checks the output's format before any work (exit 2 for an unknown extension).
void check_image_or_volume_path(const std::string& path);

}  // namespace fovea::io
