// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/image_io/image_io.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <mutex>

#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/image_io/image_writer_plugin.hpp"

namespace fovea::io {
namespace {

using ImageWriter = const char* (*)(const char*, int, int, int, const void*);

// The plugin beside the tools: <bin>/../lib/fovea/ in the build tree and in an installation (tests run from
// <build>/tests, at the same depth). Loaded once, on the first image written.
ImageWriter image_writer(const std::string& output) {
#ifdef FOVEA_IMAGE_WRITER_LINKED
    (void)output;
    return &fovea_image_write;
#endif
    static std::once_flag once;
    static ImageWriter writer = nullptr;
    static std::string problem;
    std::call_once(once, [] {
        std::error_code ec;
        const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
        const std::filesystem::path plugin = self.parent_path().parent_path() / "lib" / "fovea" / FOVEA_IMAGE_WRITER_FILE;
        void* handle = dlopen(plugin.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!handle) {
            const char* why = dlerror();
            problem = "cannot load fovea's image writer " + plugin.string() + (why ? std::string(": ") + why : std::string());
            return;
        }
        writer = reinterpret_cast<ImageWriter>(dlsym(handle, FOVEA_IMAGE_WRITER_SYMBOL));
        if (!writer) problem = plugin.string() + " has no " FOVEA_IMAGE_WRITER_SYMBOL;
    });
    if (!writer) throw InputError(output, problem);
    return writer;
}

double percentile(std::vector<float>& values, double p) {
    const std::size_t k = std::min(values.size() - 1, std::size_t(p / 100.0 * double(values.size() - 1) + 0.5));
    std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(k), values.end());
    return values[k];
}

template <class T>
std::vector<T> quantise(const Volume& image, const DisplayWindow& w, bool invert, double scale) {
    std::vector<T> out(image.samples.size());
    const double inv_width = 1.0 / (w.high - w.low);
    for (std::size_t i = 0; i < out.size(); ++i) {
        double t = (double(image.samples[i]) - w.low) * inv_width;
        t = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0);
        if (invert) t = 1.0 - t;
        out[i] = std::is_floating_point_v<T> ? T(t) : T(std::lround(t * scale));
    }
    return out;
}

}  // namespace

void add_image_output_params(cli::ParamTable& table, ImageOutputOptions& options) {
    table.add("window", options.window, "Display window for PNG/TIFF/EXR outputs (default: 0.5-99.5 percentile of the image)")
        .list_of({2})
        .named("LEVEL,WIDTH");
    table.add("invert", options.invert, "Invert the display window (dense = dark)");
    table.add("bits", options.bits, "Bits per sample of PNG and TIFF outputs (8 or 16)").at_least(8).at_most(16);
}

DisplayWindow choose_window(const Volume& image, const ImageOutputOptions& options) {
    DisplayWindow w;
    if (options.window.size() == 2) {
        if (!(options.window[1] > 0.0)) throw UsageError("--window: WIDTH must be > 0");
        w.low = options.window[0] - 0.5 * options.window[1];
        w.high = options.window[0] + 0.5 * options.window[1];
        return w;
    }
    std::vector<float> finite;
    finite.reserve(image.samples.size());
    for (float v : image.samples)
        if (std::isfinite(v)) finite.push_back(v);
    w.automatic = true;
    if (finite.empty()) return w;
    w.low = percentile(finite, 0.5);
    w.high = percentile(finite, 99.5);
    if (!(w.high > w.low)) w.high = w.low + 1.0;  // a constant image shows as black, not as NaN
    return w;
}

DisplayWindow write_image(const Volume& image, const std::string& path, const ImageOutputOptions& options) {
    const Index3& size = image.size();
    if (size[2] != 1)
        throw UsageError(path + ": PNG/TIFF/EXR hold 2-D images but the result has " + std::to_string(size[2]) +
                         " slices; write .nrrd instead");
    if (options.bits != 8 && options.bits != 16) throw UsageError("--bits: expected 8 or 16");
    const std::string ext = files::extension_of(path);
    if (!is_image_path(path)) throw UsageError(path + ": unsupported image format '" + ext + "' (use .png, .tif or .exr)");
    const DisplayWindow w = choose_window(image, options);

    files::PendingOutput pending(path, ext);
    const std::string target = pending.write_path().string();
    const int width = int(size[0]), height = int(size[1]);
    const char* error = nullptr;
    if (ext == ".exr") {
        const auto pixels = quantise<float>(image, w, options.invert, 1.0);
        error = image_writer(path)(target.c_str(), width, height, 32, pixels.data());
    } else if (options.bits == 16) {
        const auto pixels = quantise<std::uint16_t>(image, w, options.invert, 65535.0);
        error = image_writer(path)(target.c_str(), width, height, 16, pixels.data());
    } else {
        const auto pixels = quantise<std::uint8_t>(image, w, options.invert, 255.0);
        error = image_writer(path)(target.c_str(), width, height, 8, pixels.data());
    }
    if (error) throw InputError(path, error);
    pending.commit();
    return w;
}

}  // namespace fovea::io

#include "tools/volume_io/volume_io.hpp"

namespace fovea::io {

void check_image_or_volume_path(const std::string& path) {
    if (!is_image_path(path) && !is_volume_path(path))
        throw UsageError(path + ": unknown output format '" + files::extension_of(path) +
                         "' (use .png, .tif, .exr, .nrrd, .nhdr, .mha or .mhd)");
}

void write_image_or_volume(ToolContext& ctx, const Volume& result, const std::string& path,
                           const VolumeOutputOptions& volume_options, const ImageOutputOptions& image_options) {
    if (!is_image_path(path)) {
        write_volume_output(ctx, result, path, volume_options);
        return;
    }
    const DisplayWindow w = write_image(result, path, image_options);
    ctx.record_output(path, result.geometry);
    ctx.report_extra()["display_window"] = {{"low", w.low}, {"high", w.high}, {"automatic", w.automatic}};
}

}  // namespace fovea::io
