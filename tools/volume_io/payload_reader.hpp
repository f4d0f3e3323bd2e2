// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Sample data read by fovea itself (docs/methods.md 2, compression): raw, gzip or zlib payloads of NRRD, MetaImage and NIfTI
// files whose headers fovea and ITK already read. The samples are converted to float a chunk at a time straight
// into the volume, so an integer file costs no second copy, and compressed payloads inflate through ISA-L
// (deflate_codec.hpp), about twice zlib's speed. Anything else (bzip2, ASCII, skipped lines, lists of files)
// stays with ITK.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "tools/volume_io/volume_io.hpp"

namespace fovea::io {

struct PayloadSource {
    enum class Encoding { raw, gzip, zlib };
    std::string file;              // the file holding the samples
    std::uint64_t offset = 0;      // bytes before them (or before their compressed stream)
    std::uint64_t skip_inflated = 0;  // decompressed bytes before them (NIfTI's header inside a .nii.gz)
    Encoding encoding = Encoding::raw;
    bool big_endian = false;
    PixelType type = PixelType::float32;
    std::optional<std::pair<double, double>> scaling;  // NIfTI's scl_slope, scl_inter
};

// Reads `count` samples into dest as float. Throws std::runtime_error (deflate::StreamError for a bad stream)
// whose text completes "FILE: ...".
// gzip streams fovea wrote (with its chunk index, deflate_codec.hpp) inflate on `threads` threads.
void read_payload(const PayloadSource& source, std::size_t count, float* dest, int threads);

}  // namespace fovea::io
