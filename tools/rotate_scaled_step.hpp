// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// rotate-scaled (issue 7): scaled rotations and registration resampling.
// The parameters (one declaration for CLI, JSON step and --help) and the
// compute on a volume already in memory; tools/rotate_scaled.cpp is the main.
#include <optional>
#include <string>
#include <vector>

#include "libresample/affine_resample.hpp"
#include "tools/common/params.hpp"
#include "tools/common/step.hpp"
#include "tools/common/tool.hpp"
#include "tools/volume_io/volume_outputs.hpp"

namespace fovea {

struct RotateScaledOptions {
    std::string input, output;
    // The object's motion: input point p goes to centre + R S (p - centre) + translate.
    std::vector<double> rotate;  // AX,AY,AZ degrees, R = Rz Ry Rx
    std::vector<double> axis;    // with angle: R = rotation by angle about axis
    std::optional<double> angle;
    std::vector<double> scale;      // 1 or 3 factors
    std::vector<double> translate;  // mm
    std::vector<double> center;     // mm; default: the input's field-of-view centre
    std::string transform;          // ITK transform file: output -> input points (ResampleImageFilter)
    bool invert = false;
    std::string reference;  // output grid of this volume
    std::vector<double> spacing;
    std::optional<double> fill;  // default: the input's background, the median of its border samples
    std::string method = "auto";
    bool labels = false;
    std::string slice_thickness = "auto";
    std::string nan = "error";
    io::VolumeOutputOptions out;
};

void add_rotate_scaled_params(cli::ParamTable& params, RotateScaledOptions& opt);

// Usage checks that need no data (exclusive options, singular scales); UsageError.
void check_rotate_scaled_options(const RotateScaledOptions& opt);

// The transform the resampling applies (output -> input physical points), for an input of geometry g.
AffineTransform rotate_scaled_transform(const RotateScaledOptions& opt, const Geometry& input, ToolContext* ctx);

// Reads the small side files (--transform, --reference header), resamples, reports the
// factorization (order, shear factors, 90-degree split) in ctx.report_extra().
// label_type: with --labels, the pixel type the output is written in (label_map.hpp).
// The input is taken by value and freed once the resampling has read it (move it in to save its memory).
Volume rotate_scaled(ToolContext& ctx, const RotateScaledOptions& opt, Volume input, std::string* label_type = nullptr);

extern const ToolInfo rotate_scaled_info;

// rotate-scaled as a pipeline step (tools/common/step.hpp), over the functions above.
class RotateScaledStep final : public Step {
public:
    RotateScaledStep();
    const ToolInfo& info() const override { return rotate_scaled_info; }
    void check(const std::string& output, const std::vector<std::string>& keep) const override;
    // Input, output and two live intermediates of at most the output's size (the beam-shear passes).
    Estimate estimate(const Geometry& input) const override;
    Volume run(ToolContext& ctx, Volume input, const std::string& input_name, const std::string& output) override;

private:
    RotateScaledOptions opt_;
};

}  // namespace fovea
