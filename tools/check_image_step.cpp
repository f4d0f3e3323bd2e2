// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/check_image_step.hpp"

#include <algorithm>
#include <cmath>

#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/nan_policy.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea {
namespace {

const ToolInfo check_image_info{
    "fovea-check-image", "A registration check picture: a volume resampled into a reference grid, against the reference",
    "Both volumes must share the reference's grid (resample the moving one first, e.g. rotate-scaled --reference). "
    "One plane through them (the middle slice unless --slice) is windowed per volume on its own 0.5-99.5 "
    "percentiles, so different modalities compare, then shown as a checkerboard of alternating tiles (edges that "
    "continue across tile borders mean a good registration) or as a 50/50 blend.",
    false};

// Index axes (u, v) spanning the plane and the axis across it.
struct PlaneAxes {
    int u, v, w;
};
PlaneAxes plane_axes(const std::string& plane) {
    if (plane == "axial") return {0, 1, 2};
    if (plane == "coronal") return {0, 2, 1};
    return {1, 2, 0};  // sagittal
}

// Samples mapped to 0..1 by their own 0.5 and 99.5 percentiles.
std::vector<float> normalised_plane(const Volume& v, const PlaneAxes& a, std::size_t slice) {
    const Index3& n = v.size();
    std::vector<float> plane(n[a.u] * n[a.v]);
    for (std::size_t j = 0; j < n[a.v]; ++j)
        for (std::size_t i = 0; i < n[a.u]; ++i) {
            Index3 idx{};
            idx[a.u] = i, idx[a.v] = j, idx[a.w] = slice;
            plane[i + n[a.u] * j] = v.at(idx[0], idx[1], idx[2]);
        }
    std::vector<float> sorted;
    for (float s : plane)
        if (std::isfinite(s)) sorted.push_back(s);
    if (sorted.empty()) return std::vector<float>(plane.size(), 0.0f);
    auto at = [&](double p) {
        const auto k = std::size_t(std::llround(p * double(sorted.size() - 1)));
        std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(k), sorted.end());
        return double(sorted[k]);
    };
    const double low = at(0.005), high = std::max(at(0.995), low + 1e-12);
    for (float& s : plane) s = std::isfinite(s) ? float(std::clamp((double(s) - low) / (high - low), 0.0, 1.0)) : 0.0f;
    return plane;
}

}  // namespace

CheckImageStep::CheckImageStep() {
    using cli::ParamRole;
    CheckImageOptions& opt = opt_;
    cli::ParamTable& params = params_;
    params.add("input", opt.input, "The volume resampled into the reference's grid (.nrrd .nhdr .mha .mhd, - for stdin)")
        .as(ParamRole::input)
        .must();
    params.add("output", opt.output, "Check picture (.png .tif .exr) or .nrrd (values 0..1)").as(ParamRole::output).must();
    params.add("reference", opt.reference, "The reference (fixed) volume").named("REF").must();
    params.add("mode", opt.mode, "checkerboard of alternating tiles, or a 50/50 blend").one_of({"checkerboard", "blend"});
    params.add("plane", opt.plane, "Index plane shown: axial (i,j), coronal (i,k), sagittal (j,k)").one_of({"axial", "coronal", "sagittal"});
    params.add("slice", opt.slice, "Slice index across the plane [default: the middle one]").at_least(0);
    params.add("tiles", opt.tiles, "Checkerboard tiles along the longer side").at_least(2).at_most(256);
    add_nan_param(params, opt.nan);
    io::add_volume_output_params(params, opt.volume_out);
    io::add_image_output_params(params, opt.image_out);
}

const ToolInfo& CheckImageStep::info() const { return check_image_info; }

void CheckImageStep::check(const std::string& output, const std::vector<std::string>& keep) const {
    if (opt_.reference.empty()) throw UsageError("--reference: required");
    if (output.empty()) return;
    std::vector<std::string> inputs = keep;
    inputs.push_back(opt_.reference);
    files::check_output_path(output, inputs);
    io::check_image_or_volume_path(output);
}

Volume CheckImageStep::run(ToolContext& ctx, Volume moving, const std::string& input_name, const std::string& output) {
    const CheckImageOptions& opt = opt_;
    Volume reference = [&] {
        auto stage = ctx.stage("read reference");
        return std::move(io::read_volume(opt.reference).volume);
    }();
    apply_nan_policy(ctx, moving, input_name, opt.nan);
    apply_nan_policy(ctx, reference, opt.reference, opt.nan);
    ctx.record_input(opt.reference, reference.geometry);
    const Geometry &g = reference.geometry, &m = moving.geometry;
    if (m.size != g.size)
        throw InputError(input_name, "its size differs from the reference " + opt.reference +
                                         "'s: resample it into the reference grid first (rotate-scaled --reference)");
    double mismatch = 0.0;
    for (int a = 0; a < 3; ++a) mismatch = std::max({mismatch, std::abs(m.origin[a] - g.origin[a]) / g.spacing[a],
                                                     std::abs(m.spacing[a] - g.spacing[a]) / g.spacing[a]});
    if (mismatch > 1e-3) ctx.warn(input_name + ": its grid is not exactly the reference's (origin or spacing differ); compared sample by sample");

    const PlaneAxes a = plane_axes(opt.plane);
    const std::size_t depth = g.size[a.w];
    const std::size_t slice = opt.slice ? std::size_t(*opt.slice) : depth / 2;
    if (slice >= depth) throw UsageError("--slice: " + std::to_string(slice) + " is past the " + std::to_string(depth) + " slices across the " + opt.plane + " plane");
    const std::vector<float> fixed = normalised_plane(reference, a, slice), other = normalised_plane(moving, a, slice);

    Geometry pg;
    pg.size = {g.size[a.u], g.size[a.v], 1};
    pg.spacing = {g.spacing[a.u], g.spacing[a.v], g.spacing[a.w]};
    Vec3 index{};
    index[a.w] = double(slice);
    pg.origin = g.index_to_physical(index);
    for (int r = 0; r < 3; ++r) pg.direction[r] = {g.direction[r][a.u], g.direction[r][a.v], g.direction[r][a.w]};
    Volume picture(pg);
    const std::size_t tile = std::max<std::size_t>(1, (std::max(pg.size[0], pg.size[1]) + std::size_t(opt.tiles) - 1) / std::size_t(opt.tiles));
    for (std::size_t j = 0; j < pg.size[1]; ++j)
        for (std::size_t i = 0; i < pg.size[0]; ++i) {
            const std::size_t k = i + pg.size[0] * j;
            picture.samples[k] = opt.mode == "blend" ? 0.5f * (fixed[k] + other[k]) : ((i / tile + j / tile) % 2 ? other[k] : fixed[k]);
        }
    picture.metadata["fovea_check_image"] = opt.mode + ", " + opt.plane + " slice " + std::to_string(slice) + ", reference " + opt.reference;
    ctx.report_extra()["slice"] = slice;
    ctx.report_extra()["tile_pixels"] = tile;
    if (!output.empty()) {
        io::ImageOutputOptions image = opt.image_out;
        if (image.window.empty()) image.window = {0.5, 1.0};  // both sides are already windowed to 0..1
        auto stage = ctx.stage("write");
        io::write_image_or_volume(ctx, picture, output, opt.volume_out, image);
    }
    return picture;
}

}  // namespace fovea
