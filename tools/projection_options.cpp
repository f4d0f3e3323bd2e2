// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/projection_options.hpp"

#include <any>
#include <cmath>
#include <cstdio>

#include "tools/common/errors.hpp"
#include "tools/common/stability_zones.hpp"
#include "tools/spectrum_cache.hpp"

namespace fovea {
namespace {

Vec3 vec3(const std::vector<double>& v) { return {v[0], v[1], v[2]}; }

}  // namespace

void add_projection_params(cli::ParamTable& params, ProjectionOptions& opt) {
    params.add("direction", opt.direction, "Ray direction (physical LPS) [default: --view 0,0, frontal]").list_of({3}).named("X,Y,Z");
    params.add("view", opt.view,
               "Azimuth,elevation in degrees: d = (cos el sin az, cos el cos az, -sin el); 0,0 frontal (rays anterior to "
               "posterior), 90,0 lateral (right to left), 0,90 from above")
        .list_of({2})
        .named("AZ,EL");
    params.add("up", opt.up, "Patient direction at the top of the image [default: superior; anterior for views along z]")
        .list_of({3})
        .named("X,Y,Z");
    params.add("detector", opt.detector, "Detector pixels [default: covering the volume's diagonal]").list_of({1, 2}).named("W[,H]").at_least(1);
    params.add("pixel", opt.pixel, "Detector pixel size in mm [default: the smallest voxel spacing]").named("MM");
    params.add("pad", opt.pad,
               "Zero padding as a fraction of each axis ([W&R]: 0.2 with cubic, 1.0 with linear); 0.5 with bspline3 is within 4 % "
               "of the exact-slice floor (docs/benchmarks_fvr.md)")
        .at_least(0.0)
        .at_most(4.0);
    params.add("interp", opt.interp,
               "Spectrum interpolation; bspline3 (prefiltered, no extra cost per view) measured about 2x more accurate than "
               "cubic at 20 % padding (docs/benchmarks_fvr.md)")
        .one_of({"linear", "cubic", "bspline3"});
    params.add("oversample", opt.oversample, "Slice sampling step F0/OVERSAMPLE: the 2-D FFT spans this many volume extents").at_least(1.0).at_most(8.0);
    params.add("premultiply", opt.premultiply,
               "Divide the volume by the kernel's spatial transform (removes dishing, raises aliasing): auto along the index "
               "axes on which the views interpolate (not along one a view samples on whole bins, e.g. an axis-aligned "
               "ray), on along all three, off")
        .one_of({"auto", "on", "off"});
    params.add("keep-outside", opt.keep_outside,
               "fourier: keep the values of pixels whose rays miss the volume (aliasing replicas), instead of 0");
    params.add("offset", opt.offset, "Add this to every sample before projecting (1024 makes CT air 0 in HU)").named("VALUE");
    params.add("clamp-below", opt.clamp_below,
               "Raise samples below VALUE to VALUE, before --offset (-1024 makes a CT's padding outside its scan circle, "
               "e.g. -3024, air)")
        .named("VALUE");
    params.add("spectrum-cache", opt.spectrum_cache,
               "Keep the volume's padded spectrum in FILE; later runs on the same volume and parameters skip the 3-D FFT "
               "(a cache from other data or parameters is refused)")
        .named("FILE");
    params.add("spectrum-encoding", opt.spectrum_encoding, "How --spectrum-cache stores bins (int16: one linear scale per volume)")
        .one_of({"float", "int16"});
}

ViewRequest view_request(const ProjectionOptions& opt) {
    if (!opt.direction.empty() && !opt.view.empty()) throw UsageError("--direction and --view: give one of them");
    ViewRequest r{view_direction(0.0, 0.0), std::nullopt, std::nullopt, std::nullopt};
    if (!opt.direction.empty()) r.direction = vec3(opt.direction);
    if (!opt.view.empty()) r.direction = view_direction(opt.view[0], opt.view[1]);
    if (!opt.up.empty()) r.up = vec3(opt.up);
    if (!opt.detector.empty()) {
        r.width = std::size_t(opt.detector[0]);
        r.height = std::size_t(opt.detector.size() == 2 ? opt.detector[1] : opt.detector[0]);
    }
    try {
        (void)make_detector(r.direction, r.up, 1, 1, 1.0, {0.0, 0.0, 0.0});
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--direction/--view/--up/--detector/--pixel: ") + e.what());
    }
    return r;
}

Detector view_detector(const Geometry& g, const ViewRequest& view, const Vec3& direction, std::optional<Vec3> up,
                       const ProjectionOptions& opt) {
    try {
        return default_detector(g, direction, up, view.width, view.height, opt.pixel);
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--direction/--view/--up/--detector/--pixel: ") + e.what());
    }
}

SliceGrid view_slice_grid(const Geometry& g, const Detector& det, const ProjectionOptions& opt) {
    return slice_grid(g, det, opt.oversample);
}

std::array<bool, 3> premultiplied_axes(const Geometry& g, const ProjectionOptions& opt, const std::vector<Detector>& views) {
    if (opt.premultiply == "off") return {false, false, false};
    if (opt.premultiply == "on") return {true, true, true};
    std::array<bool, 3> axes{true, true, true};
    const Index3 padded = padded_size(g.size, opt.pad);
    for (const Detector& det : views) {
        const std::array<bool, 3> whole = whole_bin_axes(g, padded, det, view_slice_grid(g, det, opt));
        for (std::size_t a = 0; a < 3; ++a) axes[a] = axes[a] && !whole[a];
    }
    return axes;
}

void apply_outside_policy(Volume& image, const Detector& det, const Geometry& volume, const ProjectionOptions& opt) {
    if (!opt.keep_outside) zero_outside_volume(image, det, volume);
}

namespace {

struct BorderStats {
    double mean = 0.0;           // over the samples on the volume's faces
    double air = 0.0;            // the share of them in [-1100, -900]: air of a CT in HU
    double below_padding = 0.0;  // the share of them below -1500: a CT's padding outside its scan circle
    double range = 0.0;          // the largest |sample| of the volume
};

BorderStats border_stats(const Volume& v) {
    BorderStats b;
    const ValueRange all = value_range(v);
    b.range = std::max(std::abs(double(all.min)), std::abs(double(all.max)));
    const std::vector<float> faces = face_samples(v);
    std::size_t padding = 0, air = 0;
    for (float s : faces) {
        b.mean += s;
        padding += s < -1500.0f;
        air += s >= -1100.0f && s <= -900.0f;
    }
    const double count = double(std::max<std::size_t>(1, faces.size()));
    b.mean /= count;
    b.below_padding = double(padding) / count;
    b.air = double(air) / count;
    return b;
}

bool far_from_zero(const BorderStats& b) { return b.range > 0.0 && std::abs(b.mean) > 0.25 * b.range; }

std::string number(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.4g", v);
    return text;
}

}  // namespace

// Projections treat everything outside the volume as 0; a border far from 0 (CT air at -1024 HU)
// projects as a bright box and aliases in Fourier views.
void prepare_volume(ToolContext& ctx, Volume& v, const ProjectionOptions& opt, const std::string& file) {
    const BorderStats as_read = border_stats(v);
    if (opt.clamp_below)
        for (float& s : v.samples) s = std::max(s, float(*opt.clamp_below));
    if (opt.offset != 0.0)
        for (float& s : v.samples) s = float(double(s) + opt.offset);
    const BorderStats now = border_stats(v);
    ctx.report_extra()["border_mean"] = now.mean;
    // Padding at -3024 shows as a box even when the border's mean is not far from 0 (the scan circle's air
    // and the padding average out): it is judged on its own.
    const bool padding = !opt.clamp_below && as_read.below_padding > 0.05;
    if (!padding && !far_from_zero(now)) return;
    const std::string lead = file + ": the volume's border averages " + number(now.mean) +
                             (padding ? "" : ", far from 0") + ": projections will show its box; ";
    if (padding)
        ctx.warn(lead + number(100.0 * as_read.below_padding) + " % of it lies below -1500 (a CT's padding outside its scan "
                 "circle, e.g. -3024): --clamp-below -1024 makes that air" + (opt.offset == 1024.0 ? "" : ", and --offset 1024 makes air 0"));
    else if (opt.offset != 0.0 && !far_from_zero(as_read))
        ctx.warn(lead + "it averages " + number(as_read.mean) + " without --offset " + number(opt.offset) + ": drop the offset");
    else if (opt.offset == 0.0 && as_read.air > 0.25)
        ctx.warn(lead + number(100.0 * as_read.air) + " % of it is CT air in HU (about -1024): use --offset 1024");
    else
        ctx.warn(lead + "it holds signal, not background (MR, or a field of view that cuts through the body): --offset " +
                 number(opt.offset - now.mean) + " removes its mean, not its edges");
}

namespace {

VolumeSpectrum spectrum_from_cache_or_computed(ToolContext& ctx, const Volume& volume, const ProjectionOptions& opt,
                                               const SpectrumOptions& so) {
    if (!opt.spectrum_cache.empty()) {
        auto stage = ctx.stage("spectrum cache read");
        if (auto cached = io::load_spectrum_cache(opt.spectrum_cache, volume, so)) {
            ctx.report_extra()["spectrum_cache"] = "used";
            return std::move(*cached);
        }
    }
    auto stage = ctx.stage("spectrum");
    VolumeSpectrum computed = compute_spectrum(volume, so, ctx.plans(ctx.threads()), ctx.threads());
    if (!opt.spectrum_cache.empty()) {
        const auto encoding = opt.spectrum_encoding == "int16" ? io::SpectrumEncoding::int16 : io::SpectrumEncoding::float32;
        const double error = io::save_spectrum_cache(opt.spectrum_cache, computed, volume, encoding);
        ctx.report_extra()["spectrum_cache"] = "written";
        ctx.report_extra()["spectrum_quantisation_error"] = error;
        // Later runs read the quantised bins: use them now too, so every run gives the same image.
        if (encoding == io::SpectrumEncoding::int16)
            if (auto cached = io::load_spectrum_cache(opt.spectrum_cache, volume, so)) return std::move(*cached);
    }
    return computed;
}

}  // namespace

std::shared_ptr<const VolumeSpectrum> volume_spectrum(ToolContext& ctx, const Volume& volume, const ProjectionOptions& opt,
                                                      const std::vector<Detector>& views) {
    if (const double limit = stability::fvr_min_pad(opt.interp); opt.pad < limit) {
        char text[320];
        std::snprintf(text, sizeof text,
                      "--interp %s with --pad %.3g (under %.2g): aliasing makes the projection over 2x less accurate "
                      "than the defaults, --interp bspline3 --pad 0.5 (docs/stability.md)%s",
                      opt.interp.c_str(), opt.pad, limit, opt.interp == "linear" ? "; or use --pad 1" : "");
        ctx.warn(text);
    }
    SpectrumOptions so;
    so.pad = opt.pad;
    so.interp = parse_spectrum_interp(opt.interp);
    so.premultiply = premultiplied_axes(volume.geometry, opt, views);
    ctx.report_extra()["premultiplied_axes"] = {so.premultiply[0], so.premultiply[1], so.premultiply[2]};
    std::shared_ptr<const VolumeSpectrum> spectrum;
    StepMemo* memo = ctx.shared_memo();
    if (!memo) {
        // A standalone run has no later step to share with: no fingerprint (8 ms at 256^3).
        spectrum = std::make_shared<const VolumeSpectrum>(spectrum_from_cache_or_computed(ctx, volume, opt, so));
    } else {
        // The memo key: what the spectrum is a function of. An int16 --spectrum-cache changes the bins
        // (quantised), so its path and encoding belong to the key too.
        std::string key;
        {
            auto stage = ctx.stage("spectrum lookup");
            char text[160];
            std::snprintf(text, sizeof text, "fvr-spectrum %016llx pad %.17g %s premultiplied %d%d%d",
                          (unsigned long long)io::volume_fingerprint(volume), so.pad, spectrum_interp_name(so.interp),
                          int(so.premultiply[0]), int(so.premultiply[1]), int(so.premultiply[2]));
            key = text;
            if (!opt.spectrum_cache.empty() && opt.spectrum_encoding == "int16") key += " int16-cache " + opt.spectrum_cache;
        }
        if (memo->key == key) {
            spectrum = std::any_cast<std::shared_ptr<const VolumeSpectrum>>(memo->value);
            ctx.report_extra()["spectrum_shared"] = "reused from an earlier step of this pipeline";
        } else {
            memo->clear();  // the old product is not needed while this one is computed
            spectrum = std::make_shared<const VolumeSpectrum>(spectrum_from_cache_or_computed(ctx, volume, opt, so));
            memo->key = key;
            memo->value = spectrum;
        }
    }
    ctx.report_extra()["padded_size"] = spectrum->padded;
    return spectrum;
}

}  // namespace fovea
