// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// fovea's own writers of NRRD (.nrrd, .nhdr + data), MetaImage (.mha, .mhd + data) and NIfTI-1 (.nii, .nii.gz)
// (docs/methods.md 2, compression). The samples are converted to the output type a chunk at a time as the file is written,
// so a typed output costs no second copy of the volume, and compressed outputs are deflated on every thread
// (deflate_codec.hpp). Plain C++: the headers are the formats' own text and bytes; ITK reads them back in tests.
#include <cstddef>
#include <filesystem>

#include "libresample/volume.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea::io {

// Writes `volume` (with `metadata`, format keys already left out) to `path`, whose extension names the format;
// detached data files go beside it. Returns the count of samples clamped to the type's range (NaN counts).
// Throws InputError(shown_name, ...) on a failed write (a full disk is named as such).
std::size_t write_volume_file(const Volume& volume, const Metadata& metadata, const std::filesystem::path& path,
                              const std::string& shown_name, const WriteOptions& options);

// A volume of `count` float components per voxel, interleaved (NRRD with a first axis of kind "vector",
// MetaImage with ElementNumberOfChannels; not NIfTI).
void write_vector_volume_file(const float* components, int count, const Geometry& geometry, const Metadata& metadata,
                              const std::filesystem::path& path, const std::string& shown_name, const WriteOptions& options);

}  // namespace fovea::io
