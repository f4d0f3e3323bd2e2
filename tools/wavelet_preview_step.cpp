// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/wavelet_preview_step.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "libfvr/fourier_wavelets.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/counted.hpp"
#include "tools/common/nan_policy.hpp"
#include "tools/wavelet_stream.hpp"

namespace fovea {
namespace {

// The pixels fvr-project sets to 0 (rays that miss the volume), found once per view: the
// geometric test per pixel costs more than a level's reconstruction (measured 3-4 ms per level at
// 445^2 pixels), the mask a copy. Empty with --keep-outside.
std::vector<unsigned char> outside_mask(const Detector& det, const Geometry& volume, const ProjectionOptions& options) {
    if (options.keep_outside) return {};
    Volume ones(det.geometry(), Volume::Uninitialised{});
    std::fill(ones.samples.begin(), ones.samples.end(), 1.0f);
    zero_outside_volume(ones, det, volume);
    std::vector<unsigned char> mask(ones.samples.size());
    for (std::size_t i = 0; i < mask.size(); ++i) mask[i] = ones.samples[i] == 0.0f;
    return mask;
}

void apply_mask(Volume& image, const std::vector<unsigned char>& outside) {
    for (std::size_t i = 0; i < outside.size(); ++i)
        if (outside[i]) image.samples[i] = 0.0f;
}

double link_seconds(std::size_t bytes) { return double(bytes) * 8.0 / 1e6; }  // a 1 Mbit/s link

Volume labelled(Volume image, const WaveletPreviewOptions& opt, std::size_t level) {
    image.metadata["fovea_wavelet_level"] = std::to_string(level);
    image.metadata["fovea_projection"] = "fourier-wavelet (" + opt.wavelet + ", " + opt.projection.interp + ")";
    image.metadata["units"] = "intensity x mm";
    return image;
}

void write_level(ToolContext& ctx, const Volume& image, const std::string& prefix, std::size_t level, const WaveletPreviewOptions& opt) {
    if (prefix.empty()) return;
    const std::string path = wavelet_level_path(prefix, level);
    auto stage = ctx.stage("write " + path);
    io::write_image_or_volume(ctx, image, path, opt.volume_out, opt.image_out);
}

const ToolInfo wavelet_preview_info{
    "wavelet-preview", "Progressive X-ray previews by Fourier-wavelet volume rendering, and their coefficient stream",
    "The fvr-project slice is decomposed in Fourier space (quadrant averaging, level filters subsampled from "
    "the level-0 DFTs) and reconstructed progressively: the level-M approximation first, then each detail "
    "level added at full resolution (non-pyramidal). With --stream the coefficients go to a file a client "
    "can render from any prefix (--decode FILE --bytes K).",
    true};

}  // namespace

std::string wavelet_level_path(const std::string& prefix, std::size_t level) {
    const std::filesystem::path p(prefix);
    const std::string ext = p.has_extension() ? p.extension().string() : ".png";
    return (p.parent_path() / (p.stem().string() + "_L" + std::to_string(level) + ext)).string();
}

WaveletPreviewStep::WaveletPreviewStep() {
    using cli::ParamRole;
    WaveletPreviewOptions& opt = opt_;
    cli::ParamTable& params = params_;
    params.add("input", opt.input, "Input volume (.nrrd .nhdr .mha .mhd) or - for stdin (not with --decode)").as(ParamRole::input);
    params.add("output", opt.output,
               "Image prefix: PREFIX_L<M>.png ... PREFIX_L0.png (the extension picks the format); with --decode, the output image")
        .as(ParamRole::output)
        .must();
    add_projection_params(params, opt.projection);
    params.add("wavelet", opt.wavelet, "haar, or bspline2: biorthogonal linear B-spline (5-tap synthesis, 41-tap analysis)")
        .one_of({"haar", "bspline2"});
    params.add("levels", opt.levels, "Decomposition levels M [default: 3, or fewer where the filters do not fit]").at_least(1).at_most(12);
    params.add("stream", opt.stream, "Also write the progressive int16 coefficient stream to FILE").named("FILE");
    params.add("decode", opt.decode, "Client: render from a stream FILE (any prefix of it) instead of a volume").named("FILE");
    params.add("bytes", opt.bytes, "--decode: use only the first K bytes of the stream").named("K").at_least(0);
    params.add("level", opt.level, "--decode: render this level (it must be within the prefix)").at_least(0);
    add_nan_param(params, opt.nan);
    io::add_volume_output_params(params, opt.volume_out);
    io::add_image_output_params(params, opt.image_out);
}

const ToolInfo& WaveletPreviewStep::info() const { return wavelet_preview_info; }

void WaveletPreviewStep::check(const std::string& output, const std::vector<std::string>& keep) const {
    const WaveletPreviewOptions& opt = opt_;
    if (!opt.decode.empty()) throw UsageError("--decode: the client reads a stream, not a volume (not with an input)");
    if (opt.bytes || opt.level) throw UsageError("--bytes/--level: only with --decode");
    parse_wavelet(opt.wavelet);
    view_request(opt.projection);
    std::vector<std::string> inputs = keep;
    inputs.push_back(opt.stream);
    if (!output.empty()) {
        for (std::size_t j = 0; j <= 16; ++j) files::check_output_path(wavelet_level_path(output, j), inputs);
        io::check_image_or_volume_path(wavelet_level_path(output, 0));
    }
    if (!opt.stream.empty()) files::check_output_path(opt.stream, keep);
}

// The volume, its padded real copy and the padded half spectrum (complex float):
// 4 bytes per voxel and about 12 per padded voxel (measured peak RSS on a 256x256x108
// CT stays about 15 % under this plus the process's resident libraries).
Step::Estimate WaveletPreviewStep::estimate(const Geometry& input) const {
    double padded = 1.0;
    for (int a = 0; a < 3; ++a) padded *= std::ceil(double(input.size[a]) * (1.0 + opt_.projection.pad));
    const double volume = 4.0 * double(input.voxel_count());
    return {volume + 12.0 * padded, input};
}

// The levels default to 3 (fewer when the filters do not fit the slice grid, known only at run time).
std::vector<std::string> WaveletPreviewStep::planned_outputs(const std::string& output) const {
    std::vector<std::string> out;
    if (!output.empty())
        for (int j = opt_.levels.value_or(3); j >= 0; --j) out.push_back(wavelet_level_path(output, std::size_t(j)));
    if (!opt_.stream.empty()) out.push_back(opt_.stream);
    return out;
}

Volume WaveletPreviewStep::run(ToolContext& ctx, Volume volume, const std::string& input_name, const std::string& output) {
    const WaveletPreviewOptions& opt = opt_;
    const Wavelet wavelet = parse_wavelet(opt.wavelet);
    const ViewRequest view = view_request(opt.projection);
    apply_nan_policy(ctx, volume, input_name, opt.nan);
    prepare_volume(ctx, volume, opt.projection, input_name);
    const Detector det = view_detector(volume.geometry, view, view.direction, view.up, opt.projection);
    const std::shared_ptr<const VolumeSpectrum> shared_spectrum = volume_spectrum(ctx, volume, opt.projection, {det});
    const VolumeSpectrum& spectrum = *shared_spectrum;

    // fvr-project's slice grid (a multiple of 2^3, so the default levels halve it as it is); the
    // level count is checked against the filter length.
    const std::size_t requested = opt.levels ? std::size_t(*opt.levels) : 0;
    const SliceGrid grid = view_slice_grid(volume.geometry, det, opt.projection);
    SliceSpectrum slice = [&] {
        auto stage = ctx.stage("slice extraction");
        SliceSpectrum extracted = extract_slice(spectrum, det, grid, ctx.threads());
        const std::size_t multiple = std::size_t(1) << requested;
        if (requested <= 3 || (grid.width % multiple == 0 && grid.height % multiple == 0)) return extracted;
        // More levels need sides divisible by 2^M: the same image on a bigger grid (two more FFTs),
        // so that level 0 cropped to the detector is still fvr-project's image.
        auto divisible = [&](std::size_t n) {
            n = fft::fast_length(n);
            while (n % multiple != 0) n = fft::fast_length(n + 1);
            return n;
        };
        return regrid_slice(std::move(extracted), grid, divisible(grid.width), divisible(grid.height), ctx.plans(1));
    }();
    const std::size_t levels = requested ? requested : std::min<std::size_t>(3, max_levels(slice.width, slice.height, wavelet));
    if (!requested && levels < 3)
        ctx.warn(counted(levels, "level") + " instead of the default 3: " + opt.wavelet + "'s " +
                 std::to_string(analysis_length(wavelet)) + "-tap analysis filters need slice-grid sides of at least " +
                 std::to_string(analysis_length(wavelet) * 4) + " for 3 levels, and this view's grid is " +
                 std::to_string(slice.width) + " x " + std::to_string(slice.height) +
                 " (--wavelet haar, or a larger --oversample, allows more)");
    ctx.report_extra()["levels_requested"] = requested ? nlohmann::json(requested) : nlohmann::json("default (3)");
    if (levels > max_levels(slice.width, slice.height, wavelet))
        throw UsageError("--levels: " + std::to_string(levels) + " levels need longer sides than the " + std::to_string(slice.width) +
                         " x " + std::to_string(slice.height) + " slice grid with " + opt.wavelet + " (at most " +
                         std::to_string(max_levels(slice.width, slice.height, wavelet)) + ")");
    const FourierWaveletBands bands = [&] {
        auto stage = ctx.stage("FWD");
        return fourier_wavelet_decompose(slice, wavelet, levels, ctx.threads());
    }();
    fft::PlanCache& plans = ctx.plans(1);

    nlohmann::json per_level = nlohmann::json::array();
    io::WaveletStream stream{wavelet, levels, slice.width, slice.height, det, {}, {}};
    // The client zeroes the same pixels (--keep-outside: none), so every level it renders is this tool's.
    if (!opt.projection.keep_outside) stream.zero_outside = volume.geometry;
    auto quantise = [&](const fft::ComplexVector& band, std::size_t level, int type, nlohmann::json& entry) {
        const std::size_t w = slice.width >> level, h = slice.height >> level;
        double error = 0.0;
        stream.bands.push_back(io::quantise_band(band_to_spatial(band, w, h, plans), w, h, level, type, &error));
        entry["bytes"] = entry.value("bytes", std::size_t(0)) + 2 * w * h;
        entry["max_coefficient_error"] = std::max(entry.value("max_coefficient_error", 0.0), error);
        entry["max_coefficient_error_bound"] = std::max(entry.value("max_coefficient_error_bound", 0.0), 0.5 * stream.bands.back().scale);
    };

    ProgressiveReconstruction recon(slice.width, slice.height, wavelet, levels, ctx.threads());
    std::vector<unsigned char> outside;
    Volume image(det.geometry());
    {
        // The first preview in space, from C^M alone (a small inverse FFT): it need not wait for a
        // full-size one. The detail levels then accumulate in Fourier space (non-pyramidal).
        auto stage = ctx.stage("level " + std::to_string(levels) + " (approximation)");
        outside = outside_mask(det, volume.geometry, opt.projection);  // timed with the first preview: it needs it
        const std::vector<float> pixels =
            approximation_image(bands.approximation, slice.width, slice.height, wavelet, levels, det.width, det.height, plans);
        std::copy(pixels.begin(), pixels.end(), image.samples.begin());
        apply_mask(image, outside);
        image = labelled(std::move(image), opt, levels);
    }
    write_level(ctx, image, output, levels, opt);
    nlohmann::json approximation{{"level", levels}, {"band", "C" + std::to_string(levels)}};
    if (!opt.stream.empty()) quantise(bands.approximation, levels, 0, approximation);
    per_level.push_back(approximation);
    for (std::size_t j = levels; j >= 1; --j) {
        nlohmann::json entry{{"level", j - 1}, {"band", "D" + std::to_string(j)}};
        {
            auto stage = ctx.stage("level " + std::to_string(j - 1));
            if (j == levels) recon.add_approximation(bands.approximation);
            recon.add_details(j, &bands.details[(j - 1) * 3]);
            Volume level = slice_image(recon.spectrum(), det, plans);
            apply_mask(level, outside);
            image = labelled(std::move(level), opt, j - 1);
        }
        write_level(ctx, image, output, j - 1, opt);
        if (!opt.stream.empty())
            for (int t = 0; t < 3; ++t) quantise(bands.details[(j - 1) * 3 + std::size_t(t)], j, t + 1, entry);
        per_level.push_back(entry);
    }
    ctx.report_extra()["wavelet"] = opt.wavelet;
    ctx.report_extra()["levels"] = levels;
    ctx.report_extra()["slice_grid"] = {slice.width, slice.height};
    if (!opt.stream.empty()) {
        auto stage = ctx.stage("stream write");
        const std::string bytes = io::encode_stream(stream);
        std::size_t cumulative = bytes.size();
        for (auto& entry : per_level) cumulative -= entry["bytes"].get<std::size_t>();
        ctx.report_extra()["stream_header_bytes"] = cumulative;
        for (auto& entry : per_level) {
            cumulative += entry["bytes"].get<std::size_t>();
            entry["stream_bytes_so_far"] = cumulative;
            entry["seconds_at_1_mbit"] = link_seconds(cumulative);
        }
        files::write_text_atomic(opt.stream, bytes);
        ctx.record_output(opt.stream, det.geometry());
    }
    ctx.report_extra()["per_level"] = per_level;
    return image;
}

}  // namespace fovea
