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

// Projections treat everything outside the volume as 0; a border far from 0
// (CT air at -1024 HU) projects as a bright box and aliases in Fourier views.
void prepare_volume(ToolContext& ctx, Volume& v, const ProjectionOptions& opt, const std::string& file) {
    if (opt.offset != 0.0)
        for (float& s : v.samples) s = float(double(s) + opt.offset);
    const Index3& n = v.size();
    double border = 0.0, range = 0.0;
    std::size_t count = 0;
    for (std::size_t k = 0; k < n[2]; ++k)
        for (std::size_t j = 0; j < n[1]; ++j)
            for (std::size_t i = 0; i < n[0]; ++i) {
                range = std::max(range, std::abs(double(v.at(i, j, k))));
                if (i == 0 || j == 0 || k == 0 || i + 1 == n[0] || j + 1 == n[1] || k + 1 == n[2]) {
                    border += v.at(i, j, k);
                    ++count;
                }
            }
    border /= double(count);
    ctx.report_extra()["border_mean"] = border;
    if (range > 0.0 && std::abs(border) > 0.25 * range) {
        char text[200];
        std::snprintf(text, sizeof text, "%s: the volume's border averages %.4g, far from 0: projections will show its box; "
                      "for CT in HU use --offset 1024", file.c_str(), border);
        ctx.warn(text);
    }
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
