// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// --labels of resample-iso and rotate-scaled (docs/methods.md 4.8): a label map resampled by signed-distance
// interpolation
// (libresample/label_resample.hpp), written in the input's integer type, with each label's volume before and
// after in the report.
#include <string>

#include <functional>

#include "libresample/volume.hpp"
#include "tools/common/tool.hpp"

namespace fovea {

extern const char* const label_map_help;
// The method --labels interpolates each label's indicator with when --method is auto (docs/methods.md 4.8 says
// which measurement chose it).
extern const char* const label_map_default_method;

struct LabelMapResult {
    Volume volume;
    std::string type;  // the output pixel type: the input file's integer type, else the smallest that holds the labels
};

// `resample`: the tool's own resampling of one volume on the input grid onto the output grid; `method` names it
// for the report.
LabelMapResult resample_label_map(ToolContext& ctx, const Volume& input, const std::string& input_name,
                                  const std::function<Volume(const Volume&)>& resample, const std::string& method);

}  // namespace fovea
