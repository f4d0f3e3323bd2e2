// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Volumes of 3-component vectors (gradients): NRRD / MetaImage with three float
// components per voxel, interleaved, x fastest. A separate small piece beside volume_io, which
// stays scalar-only (its readers refuse vector pixels on purpose).
#include <string>

#include "libresample/aligned_allocator.hpp"
#include "libresample/volume.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea::io {

struct VectorVolume {
    Geometry geometry;
    AlignedVector<float> components;  // 3 per voxel: (v0, v1, v2) of voxel 0, then voxel 1, ...
    Metadata metadata;
};

// Atomic (temporary file beside the target, then renamed; '-' goes to stdout as NRRD).
// Throws UsageError for a non-volume extension, InputError when the write fails.
// Written by fovea's own writer (volume_writer.hpp): compressed on every thread with options.compress.
void write_vector_volume(const VectorVolume& volume, const std::string& path, const WriteOptions& options, const Metadata& extra = {});

// Reads a 3-component float (or convertible) vector volume. Throws InputError("FILE: problem").
VectorVolume read_vector_volume(const std::string& path);

}  // namespace fovea::io
