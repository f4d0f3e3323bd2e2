// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/fvr_project_step.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "libfvr/projection.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/nan_policy.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea {
namespace {

// PREFIX_003.png for view 3 of a turntable written as images.
std::string numbered(const std::string& path, std::size_t index) {
    const std::filesystem::path p(path);
    char suffix[16];
    std::snprintf(suffix, sizeof suffix, "_%03zu", index);
    return (p.parent_path() / (p.stem().string() + suffix + p.extension().string())).string();
}

std::string direction_text(const Vec3& d) {
    char text[96];
    std::snprintf(text, sizeof text, "%.9g,%.9g,%.9g", d[0], d[1], d[2]);
    return text;
}

const ToolInfo fvr_project_info{"fvr-project", "X-ray projection previews by Fourier volume rendering (or a spatial ray sum)",
                                "The volume's padded half spectrum is computed once; each view then samples the slice through the "
                                "origin perpendicular to the ray direction (Fourier slice theorem) and takes one 2-D inverse FFT. "
                                "Values are line integrals in intensity x mm; anisotropic spacing and oblique directions are honoured.",
                                true};

// A turntable stack: slice v is view v; the header's geometry is the first view's detector.
Volume turntable_stack(const std::vector<Volume>& images, const std::vector<Detector>& detectors) {
    Geometry g = images[0].geometry;
    g.size[2] = images.size();
    Volume stack(g);
    // Indices zero-padded to the same width: headers list keys sorted as text, and view_10 must not come before view_2.
    const std::size_t width = std::to_string(images.size() - 1).size();
    for (std::size_t v = 0; v < images.size(); ++v) {
        std::copy(images[v].samples.begin(), images[v].samples.end(), stack.samples.begin() + std::ptrdiff_t(v * images[0].samples.size()));
        std::string index = std::to_string(v);
        index.insert(0, width - index.size(), '0');
        stack.metadata["fovea_view_" + index + "_direction"] = direction_text(detectors[v].direction);
    }
    stack.metadata["fovea_projection"] = images[0].metadata.at("fovea_projection");
    stack.metadata["fovea_turntable"] = "slice k is view k; geometry is view 0's detector";
    return stack;
}

}  // namespace

FvrProjectStep::FvrProjectStep() {
    using cli::ParamRole;
    FvrProjectOptions& opt = opt_;
    cli::ParamTable& params = params_;
    params.add("input", opt.input, "Input volume (.nrrd .nhdr .mha .mhd) or - for stdin").as(ParamRole::input).must();
    params.add("output", opt.output, "Output image (.png .tif .exr) or volume (.nrrd ..., keeps values and detector geometry)")
        .as(ParamRole::output)
        .must();
    add_projection_params(params, opt.projection);
    params.add("views", opt.views, "Turntable of N views about the up axis: a 3-D NRRD stack, or numbered images").at_least(1);
    params.add("method", opt.method, "fourier: Fourier volume rendering; raysum: spatial ray-driven line integrals")
        .one_of({"fourier", "raysum"});
    params.add("raysum-step", opt.raysum_step, "raysum: sample step along each ray in mm [default: half the smallest spacing]").named("MM");
    add_nan_param(params, opt.nan);
    io::add_volume_output_params(params, opt.volume_out);
    io::add_image_output_params(params, opt.image_out);
}

const ToolInfo& FvrProjectStep::info() const { return fvr_project_info; }

void FvrProjectStep::check(const std::string& output, const std::vector<std::string>& keep) const {
    view_request(opt_.projection);
    if (output.empty()) return;
    std::vector<std::string> inputs = keep;
    inputs.push_back(opt_.projection.spectrum_cache);
    files::check_output_path(output, inputs);
    io::check_image_or_volume_path(output);
    if (opt_.views > 1 && files::is_stdio(output) && io::is_image_path(output))
        throw UsageError("--views: numbered images cannot go to stdout");
}

// The volume, its padded real copy and the padded half spectrum (complex float):
// 4 bytes per voxel and about 12 per padded voxel (measured peak RSS on a 256x256x108
// CT stays about 15 % under this plus the process's resident libraries).
Step::Estimate FvrProjectStep::estimate(const Geometry& input) const {
    double padded = 1.0;
    for (int a = 0; a < 3; ++a) padded *= std::ceil(double(input.size[a]) * (1.0 + opt_.projection.pad));
    const double volume = 4.0 * double(input.voxel_count());
    return {volume + (opt_.method == "raysum" ? volume : 12.0 * padded), input};
}

std::vector<std::string> FvrProjectStep::planned_outputs(const std::string& output) const {
    if (output.empty()) return {};
    if (opt_.views == 1 || !io::is_image_path(output)) return {output};
    std::vector<std::string> out;
    for (int v = 0; v < opt_.views; ++v) out.push_back(numbered(output, std::size_t(v)));
    return out;
}

Volume FvrProjectStep::run(ToolContext& ctx, Volume volume, const std::string& input_name, const std::string& output) {
    const FvrProjectOptions& opt = opt_;
    const ViewRequest view = view_request(opt.projection);
    apply_nan_policy(ctx, volume, input_name, opt.nan);
    prepare_volume(ctx, volume, opt.projection, input_name);

    // A turntable turns about the first view's up axis (the image's up).
    const Detector first = view_detector(volume.geometry, view, view.direction, view.up, opt.projection);
    const Vec3 turn_axis = -1.0 * first.axis_y;
    std::vector<Detector> detectors;
    for (const Vec3& d : turntable(normalized(view.direction), turn_axis, std::size_t(opt.views)))
        detectors.push_back(view_detector(volume.geometry, view, d, turn_axis, opt.projection));

    std::vector<Volume> images;
    if (opt.method == "raysum") {
        const Geometry& g = volume.geometry;
        const double step = opt.raysum_step.value_or(0.5 * std::min({g.spacing[0], g.spacing[1], g.spacing[2]}));
        auto stage = ctx.stage("raysum");
        for (const auto& det : detectors) images.push_back(project_raysum(volume, det, step, ctx.threads()));
        ctx.report_extra()["raysum_step_mm"] = step;
    } else {
        const std::shared_ptr<const VolumeSpectrum> shared_spectrum = volume_spectrum(ctx, volume, opt.projection, detectors);
        const VolumeSpectrum& spectrum = *shared_spectrum;
        auto stage = ctx.stage("views");
        FourierProjectionInfo info;
        for (const auto& det : detectors) {
            images.push_back(project_fourier(spectrum, det, opt.projection.oversample, ctx.plans(1), ctx.threads(), &info));
            apply_outside_policy(images.back(), det, volume.geometry, opt.projection);
        }
        ctx.report_extra()["slice_fft_size"] = {info.fft_width, info.fft_height};
    }
    ctx.report_extra()["views"] = images.size();
    for (std::size_t v = 0; v < images.size(); ++v) {
        images[v].metadata["fovea_projection"] = opt.method == "raysum" ? "raysum" : "fourier (" + opt.projection.interp + ")";
        images[v].metadata["fovea_direction"] = direction_text(detectors[v].direction);
        images[v].metadata["units"] = "intensity x mm";
    }
    if (images.size() == 1) {
        if (!output.empty()) {
            auto stage = ctx.stage("write");
            io::write_image_or_volume(ctx, images[0], output, opt.volume_out, opt.image_out);
        }
        return std::move(images[0]);
    }
    if (!output.empty() && io::is_image_path(output)) {
        auto stage = ctx.stage("write");
        for (std::size_t v = 0; v < images.size(); ++v)
            io::write_image_or_volume(ctx, images[v], numbered(output, v), opt.volume_out, opt.image_out);
    }
    Volume stack = turntable_stack(images, detectors);
    if (!output.empty() && !io::is_image_path(output)) {
        auto stage = ctx.stage("write");
        io::write_volume_output(ctx, stack, output, opt.volume_out);
    }
    return stack;
}

}  // namespace fovea
