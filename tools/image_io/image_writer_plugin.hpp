// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// The one call into OpenImageIO, in a plugin (libfovea_image_writer.so) that a tool loads only when it writes
// an image: OpenImageIO brings about 240 shared libraries and 0.15 s to every process that links it, which
// every step of a shell pipeline would pay even for --version (docs/methods.md 2).
// Pixels: width x height, one channel, row-major from the top; bits 8 (uint8), 16 (uint16) or 32 (float).
extern "C" {
// Returns nullptr on success, else a message (valid until the next call).
const char* fovea_image_write(const char* path, int width, int height, int bits, const void* pixels);
}

#ifdef __cplusplus
#include <string>
#include <vector>

#include "tools/common/files.hpp"

namespace fovea::io {
// .png .tif .tiff .exr: the outputs the plugin writes.
inline bool is_image_path(const std::string& path) {
    const std::string ext = files::extension_of(path);
    return ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".exr";
}
// What loading the plugin adds to a process's resident memory, for --max-memory estimates: 106 MiB measured
// (fvr-project on a 32^3 volume: peak RSS 132 MiB writing .png, 26 MiB writing .nrrd), rounded up.
constexpr double image_writer_resident_bytes = 112.0 * 1024.0 * 1024.0;
// That cost if any of a step's outputs is an image (the writer stays loaded once it is), else 0.
inline double image_writer_bytes(const std::vector<std::string>& outputs) {
    for (const std::string& out : outputs)
        if (is_image_path(out)) return image_writer_resident_bytes;
    return 0.0;
}
}  // namespace fovea::io
#endif

#define FOVEA_IMAGE_WRITER_SYMBOL "fovea_image_write"
#define FOVEA_IMAGE_WRITER_FILE "libfovea_image_writer.so"
