// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Volume files through ITK (docs/methods.md 2): .nrrd (raw/gzip), .nhdr + data,
// .mha, .mhd + raw, .nii, .nii.gz; '-' is stdin/stdout as NRRD. ITK stays behind this
// header: nothing here includes it.
#include <cstddef>
#include <string>
#include <vector>

#include "libresample/volume.hpp"
#include "tools/volume_io/slice_thickness.hpp"

namespace fovea::io {

enum class PixelType { uint8, int8, uint16, int16, uint32, int32, uint64, int64, float32, float64 };

const char* pixel_type_name(PixelType t);
std::size_t pixel_type_bytes(PixelType t);
// "float", "float32", "double", "int16", "short", ... ; throws UsageError.
PixelType parse_pixel_type(const std::string& name);
// The names accepted by --type, for help texts and choices.
std::vector<std::string> writable_pixel_type_names();

struct VolumeFileInfo {
    Geometry geometry;
    PixelType pixel_type = PixelType::float32;
    std::string format;  // "NRRD", "MetaImage" or "NIfTI"
    int dimension = 3;   // as stored: 2 or 3
    int components = 1;  // 3: a vector volume (read_volume_info with vectors allowed, read_vector_volume)
    Metadata metadata;
    std::string geometry_source;        // NIfTI: "sform", "qform" or "pixdim" (nifti_header.hpp)
    std::vector<std::string> warnings;  // about the header, for the tool to pass on
};

struct LoadedVolume {
    Volume volume;
    VolumeFileInfo info;
};

// A folder is read as a DICOM series (dicom_series.hpp; --series picks one of several): the geometry from
// the slices' own positions, `format` "DICOM". These lines list a folder's series: "UID  N files  description".
std::vector<std::string> dicom_series_lines(const std::string& folder);

// Header only: no sample data is read. Throws InputError("FILE: problem"), also for a volume of vectors
// unless allow_vectors (then components is 3), with how to take a scalar from it.
VolumeFileInfo read_volume_info(const std::string& path, bool allow_vectors = false);
// Refuses (InputError) a header whose samples, as float, exceed max_bytes (<= 0: this machine's physical
// memory) before anything is allocated for them.
// gzip payloads fovea wrote inflate on `threads` threads (payload_reader.hpp).
LoadedVolume read_volume(const std::string& path, double max_bytes = 0.0, int threads = 1);

bool is_volume_path(const std::string& path);  // by extension, or '-'
// The extensions is_volume_path accepts, for messages: ".nrrd, .nhdr, .mha, .mhd, .nii or .nii.gz".
extern const char* const volume_extensions_text;
bool nifti_path(const std::string& path);  // .nii or .nii.gz

struct WriteOptions {
    PixelType type = PixelType::float32;
    bool compress = false;  // gzip NRRD / zlib MetaImage (.nii.gz is compressed by its name)
    int compress_level = 1;  // ISA-L's 0 to 3 (deflate_codec.hpp)
    int threads = 1;         // for compressing and converting
};

struct WriteResult {
    std::size_t clamped = 0;  // samples rounded outside the type's range (or NaN) and clamped
};

// What an output's header carries: the volume's own key/values, then `extra` over them, without the keys the
// formats write themselves (ITK_..., NRRD_...).
Metadata output_metadata(const Metadata& own, const Metadata& extra);

// Atomic: written to a temporary folder beside the target, then renamed.
// `extra` key/values (provenance) are written after, and over, the volume's own.
WriteResult write_volume(const Volume& volume, const std::string& path, const WriteOptions& options = {},
                         const Metadata& extra = {});

}  // namespace fovea::io
