// wavelet-preview: progressive X-ray previews by Fourier-wavelet volume
// rendering [W&R]: the slice of fvr-project, decomposed in Fourier space
// (FWD), the coarse level-M image first, then detail levels; --stream writes
// the int16 coefficient stream a client renders from any prefix (--decode).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "libfvr/fourier_wavelets.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/tool.hpp"
#include "tools/image_io/image_io.hpp"
#include "tools/projection_options.hpp"
#include "tools/volume_io/volume_io.hpp"
#include "tools/volume_io/volume_outputs.hpp"
#include "tools/wavelet_stream.hpp"

namespace {

using namespace fovea;

struct Options {
    std::string input, output;
    ProjectionOptions projection;
    std::string wavelet = "bspline2";
    std::optional<int> levels;
    std::string stream;
    std::string decode;
    std::optional<double> bytes;  // a byte count; double holds any file size exactly
    std::optional<int> level;
    io::VolumeOutputOptions volume_out;
    io::ImageOutputOptions image_out;
};

// out/head.png -> out/head_L2.png; a prefix without extension gets .png.
std::string level_path(const std::string& prefix, std::size_t level) {
    const std::filesystem::path p(prefix);
    const std::string ext = p.has_extension() ? p.extension().string() : ".png";
    return (p.parent_path() / (p.stem().string() + "_L" + std::to_string(level) + ext)).string();
}

double link_seconds(std::size_t bytes) { return double(bytes) * 8.0 / 1e6; }  // a 1 Mbit/s link

Volume level_image(ToolContext& ctx, const ProgressiveReconstruction& recon, const Detector& det, const Options& opt,
                   std::size_t level) {
    Volume image = slice_image(recon.spectrum(), det, ctx.plans(1));
    image.metadata["fovea_wavelet_level"] = std::to_string(level);
    image.metadata["fovea_projection"] = "fourier-wavelet (" + opt.wavelet + ", " + opt.projection.interp + ")";
    image.metadata["units"] = "intensity x mm";
    return image;
}

void write_level(ToolContext& ctx, const Volume& image, const std::string& path, const Options& opt) {
    auto stage = ctx.stage("write " + path);
    io::write_image_or_volume(ctx, image, path, opt.volume_out, opt.image_out);
}

void decode(ToolContext& ctx, const Options& opt) {
    files::check_input_file(opt.decode);
    files::check_output_path(opt.output, {opt.decode});
    io::check_image_or_volume_path(opt.output);
    std::ifstream in(opt.decode, std::ios::binary);
    in.seekg(0, std::ios::end);
    const auto file_size = std::size_t(in.tellg());
    in.seekg(0);
    const std::size_t wanted = opt.bytes ? std::size_t(std::max(0.0, std::floor(*opt.bytes))) : file_size;
    std::vector<unsigned char> prefix(std::min(wanted, file_size));
    in.read(reinterpret_cast<char*>(prefix.data()), std::streamsize(prefix.size()));
    if (!in) throw InputError(opt.decode, "read failed");
    io::DecodedPrefix d = [&] {
        auto stage = ctx.stage("parse");
        return io::decode_stream_prefix(prefix.data(), prefix.size(), opt.decode);
    }();
    const io::WaveletStream& s = d.stream;
    if (d.stream.bands.empty())
        throw InputError(opt.decode, "the first " + std::to_string(prefix.size()) + " bytes hold no complete level (C" +
                                         std::to_string(s.levels) + " ends at byte " +
                                         std::to_string(d.bytes_used + 2 * (s.width >> s.levels) * (s.height >> s.levels)) + ")");
    std::size_t target = d.level_reached;
    if (opt.level) {
        if (std::size_t(*opt.level) < d.level_reached)
            throw InputError(opt.decode, "level " + std::to_string(*opt.level) + " needs more of the stream; this prefix reaches level " +
                                             std::to_string(d.level_reached));
        target = std::size_t(*opt.level);
    }
    auto stage = ctx.stage("reconstruct");
    ProgressiveReconstruction recon(s.width, s.height, s.wavelet, s.levels, ctx.threads());
    fft::PlanCache& plans = ctx.plans(1);
    recon.add_approximation(band_from_spatial(io::dequantise(s.bands[0]), s.bands[0].width, s.bands[0].height, plans));
    for (std::size_t j = s.levels; j > target; --j) {
        fft::ComplexVector d3[3];
        for (int t = 0; t < 3; ++t) {
            const io::StreamBand& b = s.bands[1 + 3 * (s.levels - j) + std::size_t(t)];
            d3[t] = band_from_spatial(io::dequantise(b), b.width, b.height, plans);
        }
        recon.add_details(j, d3);
    }
    Volume image = slice_image(recon.spectrum(), s.detector, plans);
    image.metadata["fovea_wavelet_level"] = std::to_string(target);
    io::write_image_or_volume(ctx, image, opt.output, opt.volume_out, opt.image_out);
    ctx.report_extra()["level_reached"] = d.level_reached;
    ctx.report_extra()["level_rendered"] = target;
    ctx.report_extra()["bytes_used"] = d.bytes_used;
    if (!ctx.quiet())
        std::fprintf(stderr, "wavelet-preview: %s: level %zu of %zu from %zu of %zu bytes\n", opt.decode.c_str(), target, s.levels,
                     d.bytes_used, file_size);
}

void encode(ToolContext& ctx, const Options& opt) {
    if (opt.input.empty()) throw UsageError("input: required (or --decode FILE)");
    const Wavelet wavelet = parse_wavelet(opt.wavelet);
    for (std::size_t j = 0; j <= 16; ++j) files::check_output_path(level_path(opt.output, j), {opt.input, opt.stream});
    io::check_image_or_volume_path(level_path(opt.output, 0));
    if (!opt.stream.empty()) files::check_output_path(opt.stream, {opt.input});
    const ViewRequest view = view_request(opt.projection);

    io::LoadedVolume loaded = io::read_input(ctx, opt.input);
    Volume& volume = loaded.volume;
    prepare_volume(ctx, volume, opt.projection, opt.input);
    const Detector det = view_detector(volume.geometry, view, view.direction, view.up, opt.projection);
    const VolumeSpectrum spectrum = volume_spectrum(ctx, volume, opt.projection);

    // The image grid must halve M times; the level count is checked against the filter length.
    const std::size_t requested = opt.levels ? std::size_t(*opt.levels) : 0;
    SliceSpectrum slice = [&] {
        auto stage = ctx.stage("slice extraction");
        return extract_slice(spectrum, det, opt.projection.oversample, ctx.threads(), std::size_t(1) << std::max<std::size_t>(requested, 3));
    }();
    const std::size_t levels = requested ? requested : std::min<std::size_t>(3, max_levels(slice.width, slice.height, wavelet));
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
    io::WaveletStream stream{wavelet, levels, slice.width, slice.height, det, {}};
    auto quantise = [&](const fft::ComplexVector& band, std::size_t level, int type, nlohmann::json& entry) {
        const std::size_t w = slice.width >> level, h = slice.height >> level;
        double error = 0.0;
        stream.bands.push_back(io::quantise_band(band_to_spatial(band, w, h, plans), w, h, level, type, &error));
        entry["bytes"] = entry.value("bytes", std::size_t(0)) + 2 * w * h;
        entry["max_coefficient_error"] = std::max(entry.value("max_coefficient_error", 0.0), error);
        entry["max_coefficient_error_bound"] = std::max(entry.value("max_coefficient_error_bound", 0.0), 0.5 * stream.bands.back().scale);
    };

    ProgressiveReconstruction recon(slice.width, slice.height, wavelet, levels, ctx.threads());
    Volume image;
    {
        auto stage = ctx.stage("level " + std::to_string(levels) + " (approximation)");
        recon.add_approximation(bands.approximation);
        image = level_image(ctx, recon, det, opt, levels);
    }
    write_level(ctx, image, level_path(opt.output, levels), opt);
    nlohmann::json approximation{{"level", levels}, {"band", "C" + std::to_string(levels)}};
    if (!opt.stream.empty()) quantise(bands.approximation, levels, 0, approximation);
    per_level.push_back(approximation);
    for (std::size_t j = levels; j >= 1; --j) {
        nlohmann::json entry{{"level", j - 1}, {"band", "D" + std::to_string(j)}};
        {
            auto stage = ctx.stage("level " + std::to_string(j - 1));
            recon.add_details(j, &bands.details[(j - 1) * 3]);
            image = level_image(ctx, recon, det, opt, j - 1);
        }
        write_level(ctx, image, level_path(opt.output, j - 1), opt);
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
}

}  // namespace

int main(int argc, char** argv) {
    using cli::ParamRole;
    Options opt;
    cli::ParamTable params;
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
    io::add_volume_output_params(params, opt.volume_out);
    io::add_image_output_params(params, opt.image_out);
    const ToolInfo info{"wavelet-preview", "Progressive X-ray previews by Fourier-wavelet volume rendering, and their coefficient stream",
                        "The fvr-project slice is decomposed in Fourier space (quadrant averaging, level filters subsampled from "
                        "the level-0 DFTs) and reconstructed progressively: the level-M approximation first, then each detail "
                        "level added at full resolution (non-pyramidal). With --stream the coefficients go to a file a client "
                        "can render from any prefix (--decode FILE --bytes K).",
                        true};
    return run_tool(argc, argv, info, params, [&](ToolContext& ctx) {
        if (!opt.decode.empty()) {
            if (!opt.input.empty()) throw UsageError("--decode: give the stream, not an input volume");
            decode(ctx, opt);
        } else {
            if (opt.bytes || opt.level) throw UsageError("--bytes/--level: only with --decode");
            encode(ctx, opt);
        }
    });
}
