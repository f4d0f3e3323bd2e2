// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/resample_iso_step.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>

#include "libresample/separable_resample.hpp"
#include "tools/label_map.hpp"
#include "tools/spectrum_model_choice.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/message_numbers.hpp"
#include "tools/common/nan_policy.hpp"
#include "tools/common/stability_zones.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea {
namespace {

// The parameter choices that docs/stability.md measured as failing, each one line (stability_zones.hpp).
void warn_failure_zones(ToolContext& ctx, const Volume& input, const ResampleGrid& grid, const std::string& method,
                        Boundary boundary) {
    for (int a = 0; a < 3; ++a) {
        const AxisMap& map = grid.axes[a];
        if (map.identity()) continue;
        const std::string axis = "axis " + std::to_string(a);
        if (method == "freq" && boundary == Boundary::periodic) {
            const double jump = end_to_end_jump(input, a);
            ctx.report_extra()["end_to_end_jump"][std::to_string(a)] = jump;
            if (jump > stability::periodic_jump)
                ctx.warn(axis + ": its first and last samples differ by " + two_digits(jump) +
                         "x the typical neighbour step (over " + two_digits(stability::periodic_jump) +
                         "): --boundary periodic wraps that jump around and rings near both ends (docs/stability.md); "
                         "--boundary mirror avoids it");
        }
        if (method == "freq" && map.input_size < stability::freq_min_axis_samples)
            ctx.warn(axis + " has only " + std::to_string(map.input_size) +
                     " samples: freq over/undershoots the input's range by over 5 % there (docs/stability.md); "
                     "--method linear does not");
        if (method != "freq" && method != "nearest" && map.magnification() <= stability::spatial_max_minification)
            ctx.warn(axis + ": --method " + method + " minifies (factor " + two_digits(map.magnification()) +
                     ") without low-pass filtering: components above the new Nyquist frequency alias "
                     "(docs/stability.md); --method freq removes them");
    }
}

GridRequest grid_request(const ResampleIsoOptions& opt, ToolContext* ctx) {
    GridRequest r;
    r.spacing = opt.spacing;
    r.factor = opt.factor;
    r.size = opt.size;
    r.anchor = opt.grid == "centre" ? GridAnchor::centre : GridAnchor::first_sample;
    if (!opt.like.empty()) {
        const io::VolumeFileInfo like = io::read_volume_info(opt.like);
        if (ctx) ctx->record_input(opt.like, like.geometry);
        r.like = like.geometry;
    }
    return r;
}

ResampleGrid planned_grid(const Geometry& input, const ResampleIsoOptions& opt, ToolContext* ctx) {
    const GridRequest request = grid_request(opt, ctx);
    // Bad input, not bad usage: the reference file's grid is turned against the input's.
    if (request.like && !same_direction(request.like->direction, input.direction))
        throw InputError(opt.like, "its grid's axes point other ways than the input's; resample-iso resamples along the "
                                   "input's index axes and cannot rotate: use rotate-scaled --reference " + opt.like);
    try {
        return plan_output_grid(input, request);
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("output grid: ") + e.what());
    }
}

const ToolInfo resample_iso_info{"resample-iso", "Resample a volume to isotropic (or any) spacing along its index axes",
                                 "freq evaluates each beam's trigonometric interpolant at exactly the output positions (any ratio "
                                 "and offset; FFTW where the output grid is an FFT grid, chirp-z elsewhere); minification removes "
                                 "components above the new Nyquist frequency. Axes whose spacing does not change are not touched; "
                                 "oblique volumes keep their direction.",
                                 true};

}  // namespace

ResampleIsoStep::ResampleIsoStep() {
    using cli::ParamRole;
    ResampleIsoOptions& opt = opt_;
    cli::ParamTable& params = params_;
    params.add("input", opt.input, "Input volume (.nrrd .nhdr .mha .mhd) or - for stdin").as(ParamRole::input).must();
    params.add("output", opt.output, "Output volume, or - for stdout (NRRD)").as(ParamRole::output).must();
    params.add("spacing", opt.spacing, "Output spacing in mm [default: isotropic at the smallest input spacing]")
        .list_of({1, 3})
        .named("S|SX,SY,SZ");
    params.add("factor", opt.factor, "Magnification per axis (2 = twice the samples)").list_of({1, 3}).named("F|FX,FY,FZ");
    params.add("size", opt.size, "Output size; spacing follows so the field of view is kept").list_of({1, 3}).named("NX,NY,NZ").at_least(1);
    params.add("like", opt.like, "Take the grid of this volume (same direction as the input)").named("REF");
    params.add("grid", opt.grid, "Align the output's field-of-view centre with the input's, or its first sample").one_of({"centre", "first-sample"});
    params.add("method", opt.method,
               "auto: the spectrum-matched filter for this scan's spectrum and slice profile (freq where no axis is finer); "
               "freq: trigonometric (sinc-exact) interpolation; or a spatial kernel")
        .one_of({"auto", "freq", "cubic", "linear", "nearest", "lanczos", "bspline3"});
    params.add("slice-thickness", opt.slice_thickness, slice_thickness_help).named("auto|estimate|MM");
    params.add("a", opt.a, "Keys cubic parameter (-0.5 Catmull-Rom)");
    params.add("radius", opt.radius, "Lanczos radius").at_least(1).at_most(16);
    params.add("fft", opt.fft, "freq: FFTW on the output grid where it allows, else chirp-z").one_of({"auto", "fftw", "chirpz"});
    params.add("boundary", opt.boundary, "freq: how beams are made periodic").one_of({"mirror", "periodic", "bridge", "window"});
    params.add("window", opt.window, "freq: spectral window against ringing; auto = none below magnification 2, welch above [LME]")
        .one_of({"auto", "none", "welch", "hann", "blackman"});
    params.add("clamp", opt.clamp, "Clamp the output to the input's value range (removes ringing over- and undershoot)");
    params.add("labels", opt.labels, label_map_help);
    add_nan_param(params, opt.nan);
    io::add_volume_output_params(params, opt.out);
}

const ToolInfo& ResampleIsoStep::info() const { return resample_iso_info; }

Volume ResampleIsoStep::run_labels(ToolContext& ctx, Volume input, const std::string& input_name, const std::string& output_path) {
    const ResampleIsoOptions& opt = opt_;
    if (opt.clamp) ctx.warn("--clamp does not apply to --labels (the output holds only the input's labels)");
    if (opt.method == "auto" && opt.slice_thickness != "auto") ctx.warn("--slice-thickness does not apply to --labels");
    apply_nan_policy(ctx, input, input_name, opt.nan);
    const ResampleGrid grid = planned_grid(input.geometry, opt, &ctx);
    SeparableOptions so;
    so.method = opt.method == "auto" ? label_map_default_method : opt.method;
    so.a = opt.a;
    so.radius = opt.radius;
    so.boundary = parse_boundary(opt.boundary);
    so.window = opt.window == "auto" ? SpectralWindow::none : parse_spectral_window(opt.window);
    so.fft = parse_fft_path(opt.fft);
    LabelMapResult result = resample_label_map(
        ctx, input, input_name,
        [&](const Volume& v) {
            try {
                return resample_separable(v, grid, so, ctx.plans(1), ctx.threads()).volume;
            } catch (const std::invalid_argument& e) {
                throw UsageError(e.what());
            }
        },
        so.method);
    input = Volume();
    result.volume.metadata["fovea_resample_method"] = "labels:" + so.method;
    io::drop_slice_thickness(result.volume.metadata);
    if (!output_path.empty()) {
        auto stage = ctx.stage("write");
        io::VolumeOutputOptions out = opt.out;
        out.type = result.type;
        io::write_volume_output(ctx, result.volume, output_path, out);
    }
    return std::move(result.volume);
}

void ResampleIsoStep::check(const std::string& output, const std::vector<std::string>& keep) const {
    if (output.empty()) return;
    std::vector<std::string> inputs = keep;
    inputs.push_back(opt_.like);
    files::check_output_path(output, inputs);
    if (!io::is_volume_path(output))
        throw UsageError(output + ": unsupported volume format '" + files::extension_of(output) + "'");
}

// Input, output and the intermediate after the first resampled axis (at most
// the larger of the two), the writer's copy of the output, and per-thread beam buffers (small).
Step::Estimate ResampleIsoStep::estimate(const Geometry& input) const {
    const ResampleGrid grid = planned_grid(input, opt_, nullptr);
    const double in = double(input.voxel_count()), out = double(grid.output.voxel_count());
    return {4.0 * (in + 2.0 * out + std::max(in, out)), grid.output};
}

Volume ResampleIsoStep::run(ToolContext& ctx, Volume input, const std::string& input_name, const std::string& output_path) {
    const ResampleIsoOptions& opt = opt_;
    if (opt.labels) return run_labels(ctx, std::move(input), input_name, output_path);
    const bool frequency = opt.method == "freq" || opt.method == "auto";
    if (!frequency && (opt.boundary != "mirror" || opt.window != "auto" || opt.fft != "auto"))
        ctx.warn("--boundary, --window and --fft apply to --method freq and auto only; spatial kernels use a mirror boundary");
    if (opt.method == "auto" && opt.window != "auto")
        throw UsageError("--window applies to --method freq (add --method freq); --method auto, the default, chooses its "
                         "filter from the scan");
    if (opt.method != "auto" && opt.slice_thickness != "auto")
        ctx.warn("--slice-thickness applies to --method auto only");
    apply_nan_policy(ctx, input, input_name, opt.nan);

    const ResampleGrid grid = planned_grid(input.geometry, opt, &ctx);
    SeparableOptions so;
    so.method = frequency ? "freq" : opt.method;
    so.a = opt.a;
    so.radius = opt.radius;
    so.boundary = parse_boundary(opt.boundary);
    if (opt.window != "auto") so.window = parse_spectral_window(opt.window);
    so.fft = parse_fft_path(opt.fft);

    warn_failure_zones(ctx, input, grid, so.method, so.boundary);
    if (opt.method == "auto") {
        auto stage = ctx.stage("analyse");
        std::array<std::optional<double>, 3> steps;
        for (int a = 0; a < 3; ++a)
            if (!grid.axes[a].identity()) steps[a] = grid.axes[a].step;
        const SpectrumModelChoice choice = choose_spectrum_models(input, steps, opt.slice_thickness, ctx.plans(1));
        so.window = SpectralWindow::none;  // the axes without the filter get the sinc interpolator (or anti-aliasing)
        for (int a = 0; a < 3; ++a)
            if (choice.models[a])
                so.gain[a] = spectrum_matched_gain(grid.axes[a], frequency_period(grid.axes[a].input_size, so.boundary),
                                                   *choice.models[a]);
        for (const std::string& w : choice.warnings) ctx.warn(w);
        ctx.report_extra()["auto"] = choice.report;
    }

    const ValueRange input_range = value_range(input);
    Metadata metadata = std::move(input.metadata);
    SeparableResult result = [&] {
        auto stage = ctx.stage("resample");
        try {
            // Given up: its samples are freed as soon as the first axis has read them.
            return resample_separable(std::move(input), grid, so, ctx.plans(1), ctx.threads());
        } catch (const std::invalid_argument& e) {
            throw UsageError(e.what());
        }
    }();
    Volume& output = result.volume;
    output.metadata = std::move(metadata);
    output.metadata["fovea_resample_method"] = opt.method == "cubic" || opt.method == "lanczos" ? kernel_for_method(so).spec() : opt.method;
    io::drop_slice_thickness(output.metadata);

    nlohmann::json steps = nlohmann::json::array();
    for (const auto& s : result.steps) {
        nlohmann::json j{{"axis", s.axis}, {"input_size", s.input_size}, {"output_size", s.output_size},
                         {"magnification", s.magnification}, {"operation", s.operation}};
        if (!s.window.empty()) j["window"] = s.window, j["transform_length"] = s.transform_length;
        steps.push_back(j);
    }
    ctx.report_extra()["axes"] = steps;

    if (opt.clamp) {
        std::size_t clamped = 0;
        for (float& v : output.samples)
            if (v < input_range.min || v > input_range.max) {
                v = std::clamp(v, input_range.min, input_range.max);
                ++clamped;
            }
        ctx.report_extra()["clamped_to_input_range"] = clamped;
    }
    if (!output_path.empty()) {
        auto stage = ctx.stage("write");
        io::write_volume_output(ctx, output, output_path, opt.out);
    }
    return std::move(output);
}

}  // namespace fovea
