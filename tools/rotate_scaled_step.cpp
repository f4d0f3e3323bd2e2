// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/rotate_scaled_step.hpp"

#include "tools/label_map.hpp"
#include "tools/spectrum_model_choice.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "tools/common/errors.hpp"
#include "tools/common/nan_policy.hpp"
#include "tools/common/files.hpp"
#include "tools/volume_io/transform_io.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea {
namespace {

// Beyond this the output grid is surely a mistake (a scale near 0 or a far translation).
constexpr double max_output_voxels = 4.0e9;

bool gives_motion(const RotateScaledOptions& o) {
    return !o.rotate.empty() || !o.axis.empty() || o.angle || !o.scale.empty() || !o.translate.empty() || !o.center.empty();
}

Vec3 three(const std::vector<double>& v, double fallback) {
    if (v.empty()) return {fallback, fallback, fallback};
    if (v.size() == 1) return {v[0], v[0], v[0]};
    return {v[0], v[1], v[2]};
}

nlohmann::json matrix_json(const Mat3& m) { return {m[0], m[1], m[2]}; }

nlohmann::json factorization_json(const ShearFactorization& f, const BeamShearStats& stats) {
    const char* const names[] = {"x", "y", "z"};
    nlohmann::json passes = nlohmann::json::array();
    for (std::size_t k = 0; k < f.passes.size(); ++k) {
        const auto& p = f.passes[k];
        nlohmann::json shears = nlohmann::json::object();
        for (int j = 0; j < 3; ++j)
            if (j != p.axis) shears[names[j]] = p.row[j];
        passes.push_back({{"axis", names[p.axis]},
                          {"scale", p.scale()},
                          {"shears", shears},
                          {"evaluation", k < stats.evaluation.size() ? stats.evaluation[k] : ""},
                          {"filter", k < stats.filter.size() ? stats.filter[k] : ""}});
    }
    nlohmann::json sizes = nlohmann::json::array();
    for (const auto& s : stats.intermediate_sizes) sizes.push_back(s);
    return {{"order", f.order},
            {"ninety_degree_split", f.permutation.identity() ? "none" : f.permutation.describe()},
            {"passes", passes},
            {"max_shear", f.max_shear()},
            {"intermediate_sizes", sizes},
            {"peak_buffer_mib", double(stats.peak_buffer_samples) * 4.0 / (1024.0 * 1024.0)}};
}

}  // namespace

const ToolInfo rotate_scaled_info{
    "rotate-scaled", "Rotate, scale and translate a volume, or resample it with a registration's affine transform",
    "--rotate/--axis/--angle/--scale/--translate move the object: input point p appears at "
    "centre + R S (p - centre) + translate (R = Rz Ry Rx for --rotate AX,AY,AZ, counter-clockwise about each "
    "physical axis). --transform FILE is an ITK transform applied as ResampleImageFilter does (it maps output "
    "points to input points). freq factors the map into 1-D scaled beam shears, each exact in the frequency domain, "
    "after splitting off exact 90-degree rotations; the spatial methods interpolate directly. The output grid is the "
    "bounding box of the moved input at the input's spacing and direction, or --reference's grid.",
    true};

void add_rotate_scaled_params(cli::ParamTable& params, RotateScaledOptions& opt) {
    using cli::ParamRole;
    params.add("input", opt.input, "Input volume (.nrrd .nhdr .mha .mhd) or - for stdin").as(ParamRole::input).must();
    params.add("output", opt.output, "Output volume, or - for stdout (NRRD)").as(ParamRole::output).must();
    params.add("rotate", opt.rotate, "Rotation angles in degrees about x, y, z (applied x first: R = Rz Ry Rx)")
        .list_of({3})
        .named("AX,AY,AZ");
    params.add("axis", opt.axis, "Rotation axis (physical), with --angle").list_of({3}).named("X,Y,Z");
    params.add("angle", opt.angle, "Rotation angle in degrees about --axis (counter-clockwise looking down the axis)").named("DEG");
    params.add("scale", opt.scale, "Scale factors of the object (2 = twice as large), applied before the rotation")
        .list_of({1, 3})
        .named("S|SX,SY,SZ");
    params.add("translate", opt.translate, "Translation of the object in mm, applied last").list_of({3}).named("TX,TY,TZ");
    params.add("center", opt.center, "Centre of rotation and scaling in mm [default: the volume's centre]").list_of({3}).named("X,Y,Z");
    params.add("transform", opt.transform, "ITK transform file (.tfm .txt): maps output to input points, as ResampleImageFilter")
        .named("FILE");
    params.add("invert", opt.invert, "Apply the inverse of the transform (or of the motion)");
    params.add("reference", opt.reference, "Resample onto this volume's grid (the fixed image of a registration)").named("REF");
    params.add("spacing", opt.spacing, "Output spacing in mm without --reference [default: the input's]").list_of({1, 3}).named("S|SX,SY,SZ");
    params.add("fill", opt.fill,
               "Value of output samples outside the input [default: the input's background, the median of its border "
               "samples (CT air, not a frame of 0 HU; 0 for most MR)]")
        .named("VALUE");
    params.add("method", opt.method,
               "auto: freq's beam shears with the spectrum-matched filter on each magnified axis' first pass "
               "(resample-iso's auto); freq: beam shears exact in the frequency domain; or a spatial kernel (bspline3 prefiltered)")
        .one_of({"auto", "freq", "cubic", "linear", "nearest", "bspline3"});
    params.add("slice-thickness", opt.slice_thickness, slice_thickness_help).named("auto|estimate|MM");
    params.add("labels", opt.labels, std::string(label_map_help) + "; outside the input: --fill");
    add_nan_param(params, opt.nan);
    io::add_volume_output_params(params, opt.out);
}

void check_rotate_scaled_options(const RotateScaledOptions& opt) {
    if (!opt.transform.empty() && gives_motion(opt))
        throw UsageError("--transform: give either a transform file or --rotate/--axis/--angle/--scale/--translate/--center");
    if (!opt.rotate.empty() && (!opt.axis.empty() || opt.angle))
        throw UsageError("--rotate and --axis/--angle: give one rotation");
    if (opt.axis.empty() != !opt.angle) throw UsageError("--axis and --angle: give both");
    if (!opt.axis.empty() && !(norm(three(opt.axis, 0.0)) > 0.0)) throw UsageError("--axis: the axis has zero length");
    for (double s : opt.scale)
        if (!(std::abs(s) > 1e-6) || !std::isfinite(s)) throw UsageError("--scale: factors must be non-zero (singular transform)");
    for (double s : opt.spacing)
        if (!(s > 0.0)) throw UsageError("--spacing: must be positive");
    if (!opt.reference.empty() && !opt.spacing.empty()) throw UsageError("--spacing and --reference: the reference sets the grid");
}

AffineTransform rotate_scaled_transform(const RotateScaledOptions& opt, const Geometry& input, ToolContext* ctx) {
    AffineTransform t;
    if (!opt.transform.empty()) {
        const io::LoadedTransform loaded = io::read_affine_transform(opt.transform);
        t = loaded.transform;
        if (ctx) ctx->report_extra()["transform_file"] = {{"path", opt.transform}, {"type", loaded.description}};
        if (!(std::abs(determinant(t.matrix)) > 1e-12))
            throw InputError(opt.transform, "the transform's matrix is singular (det " + std::to_string(determinant(t.matrix)) + ")");
    } else {
        Mat3 r = identity3();
        if (!opt.rotate.empty()) r = rotation_zyx(opt.rotate[0], opt.rotate[1], opt.rotate[2]);
        if (!opt.axis.empty()) r = axis_angle_rotation(three(opt.axis, 0.0), *opt.angle);
        const Vec3 s = three(opt.scale, 1.0);
        Mat3 rs = r;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) rs[i][j] *= s[j];
        const Vec3 centre = opt.center.empty() ? input.centre() : three(opt.center, 0.0);
        // The motion maps input to output points; resampling needs output -> input.
        t = inverse(centred_transform(rs, centre, three(opt.translate, 0.0)));
    }
    if (opt.invert) t = inverse(t);
    return t;
}

namespace {

Geometry rotate_scaled_grid(const RotateScaledOptions& opt, const Geometry& input, const AffineTransform& t, ToolContext* ctx) {
    Geometry grid;
    if (!opt.reference.empty()) {
        const io::VolumeFileInfo ref = io::read_volume_info(opt.reference);
        if (ctx) ctx->record_input(opt.reference, ref.geometry);
        grid = ref.geometry;
    } else {
        grid = bounding_grid(input, t, opt.spacing.empty() ? input.spacing : three(opt.spacing, 1.0));
    }
    if (double(grid.size[0]) * double(grid.size[1]) * double(grid.size[2]) > max_output_voxels)
        throw UsageError("output grid of " + std::to_string(grid.size[0]) + "x" + std::to_string(grid.size[1]) + "x" +
                         std::to_string(grid.size[2]) + " samples is too large (check --scale, --translate, --spacing)");
    return grid;
}

AffineTransform checked_transform(const RotateScaledOptions& opt, const Geometry& input, ToolContext* ctx) {
    try {
        AffineTransform t = rotate_scaled_transform(opt, input, ctx);
        (void)inverse(t);
        return t;
    } catch (const std::invalid_argument&) {
        if (opt.transform.empty()) throw UsageError("--scale: the transform is singular");
        throw InputError(opt.transform, "the transform's matrix is singular");
    }
}

// --labels: each label's signed distance resampled by the same shears or kernel; samples outside the input
// (every distance there is the fill marker) get --fill.
Volume rotate_scaled_labels(ToolContext& ctx, const RotateScaledOptions& opt, const Volume& input, const Geometry& grid,
                            const AffineTransform& t, const std::string& culprit, std::string* label_type, float fill) {
    if (opt.method == "auto" && opt.slice_thickness != "auto") ctx.warn("--slice-thickness does not apply to --labels");
    const std::string method = opt.method == "auto" ? label_map_default_method : opt.method;
    AffineResampleOptions ro;
    ro.method = parse_affine_method(method);
    ro.sinc = true;
    ro.fill = std::numeric_limits<float>::max();
    std::vector<char> outside;
    LabelMapResult result = resample_label_map(
        ctx, input, opt.input,
        [&](const Volume& v) {
            try {
                Volume r = resample_affine(v, grid, t, ro, ctx.plans(1), ctx.threads(), nullptr);
                if (outside.empty()) {
                    outside.resize(r.samples.size());
                    for (std::size_t i = 0; i < r.samples.size(); ++i) outside[i] = r.samples[i] == ro.fill;
                }
                return r;
            } catch (const std::invalid_argument& e) {
                throw InputError(culprit, e.what());
            }
        },
        method);
    std::size_t filled = 0;
    for (std::size_t i = 0; i < outside.size(); ++i)
        if (outside[i]) result.volume.samples[i] = fill, ++filled;
    if (filled == outside.size()) ctx.warn("no output sample lies inside the input: the output is all --fill");
    io::drop_slice_thickness(result.volume.metadata);
    result.volume.metadata["fovea_rotate_method"] = "labels:" + method;
    ctx.report_extra()["method"] = "labels:" + method;
    ctx.report_extra()["inside_fraction"] = 1.0 - double(filled) / double(std::max<std::size_t>(1, outside.size()));
    if (label_type) *label_type = result.type;
    return std::move(result.volume);
}

// The input's background: the median of the samples on its faces (robust to the object touching a face).
double border_median(const Volume& v) {
    std::vector<float> faces = face_samples(v);
    const auto middle = faces.begin() + std::ptrdiff_t(faces.size() / 2);
    std::nth_element(faces.begin(), middle, faces.end());
    return *middle;
}

}  // namespace

Volume rotate_scaled(ToolContext& ctx, const RotateScaledOptions& opt, Volume input, std::string* label_type) {
    check_rotate_scaled_options(opt);
    const std::string culprit = opt.transform.empty() ? "--scale/--rotate/--axis" : opt.transform;
    const AffineTransform t = checked_transform(opt, input.geometry, &ctx);
    ctx.report_extra()["transform"] = {{"maps", "output to input physical points"},
                                       {"matrix", matrix_json(t.matrix)},
                                       {"offset", t.offset}};
    const Geometry grid = rotate_scaled_grid(opt, input.geometry, t, &ctx);

    const float fill = float(opt.fill ? *opt.fill : border_median(input));
    ctx.report_extra()["fill"] = {{"value", fill}, {"from", opt.fill ? "--fill" : "the input's border (median)"}};
    AffineResampleOptions ro;
    ro.method = parse_affine_method(opt.method == "auto" ? "freq" : opt.method);
    ro.fill = fill;
    if (opt.labels) return rotate_scaled_labels(ctx, opt, input, grid, t, culprit, label_type, fill);
    if (opt.method != "auto" && opt.slice_thickness != "auto") ctx.warn("--slice-thickness applies to --method auto only");
    if (opt.method == "auto") {
        auto stage = ctx.stage("analyse");
        // Input samples per output sample along each input axis: the length of its row of the index map.
        const IndexAffine map = index_space_map(input.geometry, grid, t);
        std::array<std::optional<double>, 3> steps;
        for (int a = 0; a < 3; ++a)
            if (input.size()[a] > 1) steps[a] = std::sqrt(dot(map.linear[a], map.linear[a]));
        SpectrumModelChoice choice = choose_spectrum_models(input, steps, opt.slice_thickness, ctx.plans(1));
        ro.sinc = true;
        ro.spectrum_models = std::move(choice.models);
        for (const std::string& w : choice.warnings) ctx.warn(w);
        ctx.report_extra()["auto"] = choice.report;
    }
    AffineResampleReport rep;
    Volume out = [&] {
        auto stage = ctx.stage("resample");
        try {
            return resample_affine(std::move(input), grid, t, ro, ctx.plans(1), ctx.threads(), &rep);
        } catch (const std::invalid_argument& e) {
            throw InputError(culprit, e.what());
        }
    }();
    io::drop_slice_thickness(out.metadata);
    out.metadata["fovea_rotate_method"] = opt.method;
    ctx.report_extra()["method"] = opt.method;
    ctx.report_extra()["inside_fraction"] = double(rep.inside_samples) / double(std::max<std::size_t>(1, grid.voxel_count()));
    if (rep.factorization) ctx.report_extra()["factorization"] = factorization_json(*rep.factorization, rep.shear);
    if (rep.inside_samples == 0) ctx.warn("no output sample lies inside the input: the output is all --fill");
    return out;
}

RotateScaledStep::RotateScaledStep() { add_rotate_scaled_params(params_, opt_); }

void RotateScaledStep::check(const std::string& output, const std::vector<std::string>& keep) const {
    check_rotate_scaled_options(opt_);
    if (output.empty()) return;
    std::vector<std::string> inputs = keep;
    inputs.push_back(opt_.transform);
    inputs.push_back(opt_.reference);
    files::check_output_path(output, inputs);
    if (!io::is_volume_path(output))
        throw UsageError(output + ": unsupported volume format '" + files::extension_of(output) + "'");
}

Step::Estimate RotateScaledStep::estimate(const Geometry& input) const {
    const Geometry grid = rotate_scaled_grid(opt_, input, checked_transform(opt_, input, nullptr), nullptr);
    const double in = double(input.voxel_count()), out = double(grid.voxel_count());
    // The input and the shears' shared buffer (the intermediates' largest extents: a little over the larger of
    // input and output); --labels holds a distance map and its resampling per label besides.
    return {4.0 * (in + (opt_.labels ? 3.0 : 1.25) * std::max(in, out)), grid};
}

Volume RotateScaledStep::run(ToolContext& ctx, Volume input, const std::string& input_name, const std::string& output_path) {
    RotateScaledOptions opt = opt_;
    opt.input = input_name;
    apply_nan_policy(ctx, input, input_name, opt.nan);
    std::string label_type;
    Volume output = rotate_scaled(ctx, opt, std::move(input), &label_type);
    if (!output_path.empty()) {
        auto stage = ctx.stage("write");
        io::VolumeOutputOptions out = opt.out;
        if (opt.labels) out.type = label_type;
        io::write_volume_output(ctx, output, output_path, out);
    }
    return output;
}

}  // namespace fovea
