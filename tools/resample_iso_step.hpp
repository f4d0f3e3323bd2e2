// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// resample-iso as a step (tools/common/step.hpp): its parameters, checks and
// resampling, shared by the resample-iso executable and the pipeline runner.
#include "tools/common/step.hpp"
#include "tools/volume_io/volume_outputs.hpp"

namespace fovea {

struct ResampleIsoOptions {
    std::string input, output;
    std::vector<double> spacing, factor;
    std::vector<int> size;
    std::string like;
    std::string grid = "centre";
    std::string method = "auto";
    std::string slice_thickness = "auto";
    double a = -0.5;
    int radius = 3;
    std::string fft = "auto";
    std::string boundary = "mirror";
    std::string window = "auto";
    bool clamp = false;
    bool labels = false;
    std::string nan = "error";
    io::VolumeOutputOptions out;
};

class ResampleIsoStep final : public Step {
public:
    ResampleIsoStep();
    const ToolInfo& info() const override;
    void check(const std::string& output, const std::vector<std::string>& keep) const override;
    Estimate estimate(const Geometry& input) const override;
    Volume run(ToolContext& ctx, Volume input, const std::string& input_name, const std::string& output) override;

private:
    Volume run_labels(ToolContext& ctx, Volume input, const std::string& input_name, const std::string& output);
    ResampleIsoOptions opt_;
};

}  // namespace fovea
