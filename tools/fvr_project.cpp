// fvr-project: X-ray projection previews by Fourier volume rendering (one 3-D
// FFT, then one slice + 2-D inverse FFT per view), or by a spatial ray sum.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "libfvr/projection.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/tool.hpp"
#include "tools/image_io/image_io.hpp"
#include "tools/spectrum_cache.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace {

using namespace fovea;

struct Options {
    std::string input, output;
    std::vector<double> direction, view, up;
    int views = 1;
    std::vector<int> detector;
    std::optional<double> pixel;
    std::string method = "fourier";
    double pad = 0.2;
    std::string interp = "bspline3";
    double oversample = 2.0;
    bool premultiply = false;
    std::optional<double> raysum_step;
    double offset = 0.0;
    std::string spectrum_cache;
    std::string spectrum_encoding = "float";
    bool keep_outside = false;
    io::VolumeOutputOptions volume_out;
    io::ImageOutputOptions image_out;
};

Vec3 vec3(const std::vector<double>& v) { return {v[0], v[1], v[2]}; }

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

// Projections treat everything outside the volume as 0; a border far from 0
// (CT air at -1024 HU) projects as a bright box and aliases in Fourier views.
void warn_about_border(ToolContext& ctx, const Volume& v, const std::string& file) {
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

void run(ToolContext& ctx, const Options& opt) {
    files::check_output_path(opt.output, {opt.input, opt.spectrum_cache});
    io::check_image_or_volume_path(opt.output);
    if (!opt.direction.empty() && !opt.view.empty()) throw UsageError("--direction and --view: give one of them");
    if (opt.views < 1) throw UsageError("--views: expected >= 1");
    if (opt.views > 1 && files::is_stdio(opt.output) && io::is_image_path(opt.output))
        throw UsageError("--views: numbered images cannot go to stdout");

    Vec3 first_direction = view_direction(0.0, 0.0);
    if (!opt.direction.empty()) first_direction = vec3(opt.direction);
    if (!opt.view.empty()) first_direction = view_direction(opt.view[0], opt.view[1]);
    std::optional<Vec3> up;
    if (!opt.up.empty()) up = vec3(opt.up);
    std::optional<std::size_t> width, height;
    if (!opt.detector.empty()) {
        width = std::size_t(opt.detector[0]);
        height = std::size_t(opt.detector.size() == 2 ? opt.detector[1] : opt.detector[0]);
    }

    try {
        (void)make_detector(first_direction, up, 1, 1, 1.0, {0.0, 0.0, 0.0});  // checks direction and up before any work
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--direction/--view/--up/--detector/--pixel: ") + e.what());
    }

    io::LoadedVolume loaded = [&] {
        auto stage = ctx.stage("read");
        return io::read_volume(opt.input);
    }();
    Volume& volume = loaded.volume;
    ctx.record_input(opt.input, volume.geometry);
    if (opt.offset != 0.0)
        for (float& v : volume.samples) v = float(double(v) + opt.offset);
    warn_about_border(ctx, volume, opt.input);

    std::vector<Detector> detectors;
    try {
        const Detector first = default_detector(volume.geometry, first_direction, up, width, height, opt.pixel);
        // A turntable turns about the first view's up axis (the image's up).
        const Vec3 turn_axis = -1.0 * first.axis_y;
        for (const Vec3& d : turntable(normalized(first_direction), turn_axis, std::size_t(opt.views)))
            detectors.push_back(default_detector(volume.geometry, d, turn_axis, width, height, opt.pixel));
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--direction/--view/--up/--detector/--pixel: ") + e.what());
    }

    std::vector<Volume> images;
    if (opt.method == "raysum") {
        const Geometry& g = volume.geometry;
        const double step = opt.raysum_step.value_or(0.5 * std::min({g.spacing[0], g.spacing[1], g.spacing[2]}));
        auto stage = ctx.stage("raysum");
        for (const auto& det : detectors) images.push_back(project_raysum(volume, det, step, ctx.threads()));
        ctx.report_extra()["raysum_step_mm"] = step;
    } else {
        SpectrumOptions so;
        so.pad = opt.pad;
        so.interp = parse_spectrum_interp(opt.interp);
        so.premultiply = opt.premultiply;
        const VolumeSpectrum spectrum = [&] {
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
                if (encoding == io::SpectrumEncoding::int16) {
                    // Later runs read the quantised bins: use them now too, so every run gives the same image.
                    if (auto cached = io::load_spectrum_cache(opt.spectrum_cache, volume, so)) return std::move(*cached);
                }
            }
            return computed;
        }();
        ctx.report_extra()["padded_size"] = spectrum.padded;
        auto stage = ctx.stage("views");
        FourierProjectionInfo info;
        for (const auto& det : detectors) {
            images.push_back(project_fourier(spectrum, det, opt.oversample, ctx.plans(1), ctx.threads(), &info));
            if (!opt.keep_outside) zero_outside_volume(images.back(), det, volume.geometry);
        }
        ctx.report_extra()["slice_fft_size"] = {info.fft_width, info.fft_height};
    }
    ctx.report_extra()["views"] = images.size();

    auto stage = ctx.stage("write");
    for (std::size_t v = 0; v < images.size(); ++v) {
        images[v].metadata["fovea_projection"] = opt.method == "raysum" ? "raysum" : "fourier (" + opt.interp + ")";
        images[v].metadata["fovea_direction"] = direction_text(detectors[v].direction);
        images[v].metadata["units"] = "intensity x mm";
    }
    if (images.size() == 1) {
        io::write_image_or_volume(ctx, images[0], opt.output, opt.volume_out, opt.image_out);
        return;
    }
    if (io::is_image_path(opt.output)) {
        for (std::size_t v = 0; v < images.size(); ++v)
            io::write_image_or_volume(ctx, images[v], numbered(opt.output, v), opt.volume_out, opt.image_out);
        return;
    }
    // A turntable stack: slice v is view v; the header's geometry is the first view's detector.
    Geometry g = images[0].geometry;
    g.size[2] = images.size();
    Volume stack(g);
    for (std::size_t v = 0; v < images.size(); ++v) {
        std::copy(images[v].samples.begin(), images[v].samples.end(), stack.samples.begin() + std::ptrdiff_t(v * images[0].samples.size()));
        stack.metadata["fovea_view_" + std::to_string(v) + "_direction"] = direction_text(detectors[v].direction);
    }
    stack.metadata["fovea_projection"] = images[0].metadata["fovea_projection"];
    stack.metadata["fovea_turntable"] = "slice k is view k; geometry is view 0's detector";
    io::write_volume_output(ctx, stack, opt.output, opt.volume_out);
}

}  // namespace

int main(int argc, char** argv) {
    using cli::ParamRole;
    Options opt;
    cli::ParamTable params;
    params.add("input", opt.input, "Input volume (.nrrd .nhdr .mha .mhd) or - for stdin").as(ParamRole::input).must();
    params.add("output", opt.output, "Output image (.png .tif .exr) or volume (.nrrd ..., keeps values and detector geometry)")
        .as(ParamRole::output)
        .must();
    params.add("direction", opt.direction, "Ray direction (physical LPS) [default: --view 0,0, frontal]").list_of({3}).named("X,Y,Z");
    params.add("view", opt.view,
               "Azimuth,elevation in degrees: d = (cos el sin az, cos el cos az, -sin el); 0,0 frontal (rays anterior to "
               "posterior), 90,0 lateral (right to left), 0,90 from above")
        .list_of({2})
        .named("AZ,EL");
    params.add("up", opt.up, "Patient direction at the top of the image [default: superior; anterior for views along z]")
        .list_of({3})
        .named("X,Y,Z");
    params.add("views", opt.views, "Turntable of N views about the up axis: a 3-D NRRD stack, or numbered images").at_least(1);
    params.add("detector", opt.detector, "Detector pixels [default: covering the volume's diagonal]").list_of({1, 2}).named("W[,H]").at_least(1);
    params.add("pixel", opt.pixel, "Detector pixel size in mm [default: the smallest voxel spacing]").named("MM");
    params.add("method", opt.method, "fourier: Fourier volume rendering; raysum: spatial ray-driven line integrals")
        .one_of({"fourier", "raysum"});
    params.add("pad", opt.pad, "Zero padding as a fraction of each axis (0.2 with cubic, 1.0 with linear [W&R])").at_least(0.0).at_most(4.0);
    params.add("interp", opt.interp,
               "Spectrum interpolation; bspline3 (prefiltered, no extra cost per view) measured about 2x more accurate than "
               "cubic at 20 % padding (docs/benchmarks.md)")
        .one_of({"linear", "cubic", "bspline3"});
    params.add("oversample", opt.oversample, "Slice sampling step F0/OVERSAMPLE: the 2-D FFT spans this many volume extents").at_least(1.0).at_most(8.0);
    params.add("premultiply", opt.premultiply, "Divide the volume by the kernel's spatial transform: removes dishing, raises aliasing");
    params.add("raysum-step", opt.raysum_step, "raysum: sample step along each ray in mm [default: half the smallest spacing]").named("MM");
    params.add("offset", opt.offset, "Add this to every sample before projecting (1024 makes CT air 0 in HU)").named("VALUE");
    params.add("keep-outside", opt.keep_outside,
               "fourier: keep the values of pixels whose rays miss the volume (aliasing replicas), instead of 0");
    params.add("spectrum-cache", opt.spectrum_cache,
               "fourier: keep the volume's padded spectrum in FILE; later runs on the same volume and parameters skip the "
               "3-D FFT (a cache from other data or parameters is refused)")
        .named("FILE");
    params.add("spectrum-encoding", opt.spectrum_encoding, "How --spectrum-cache stores bins (int16: one linear scale per volume)")
        .one_of({"float", "int16"});
    io::add_volume_output_params(params, opt.volume_out);
    io::add_image_output_params(params, opt.image_out);
    const ToolInfo info{"fvr-project", "X-ray projection previews by Fourier volume rendering (or a spatial ray sum)",
                        "The volume's padded half spectrum is computed once; each view then samples the slice through the "
                        "origin perpendicular to the ray direction (Fourier slice theorem) and takes one 2-D inverse FFT. "
                        "Values are line integrals in intensity x mm; anisotropic spacing and oblique directions are honoured.",
                        true};
    return run_tool(argc, argv, info, params, [&](ToolContext& ctx) { run(ctx, opt); });
}
