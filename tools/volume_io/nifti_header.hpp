// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// fovea's own reader of NIfTI-1 headers (.nii, .nii.gz), run before ITK's NIfTI reader sees a file. It
// refuses what fovea cannot represent (4-D and vector images, NIfTI-2, header/image pairs, odd data types)
// and checks that the file can hold the samples it declares, each with one line saying why; and it chooses
// the grid the way nibabel documents it (Nifti1Header.get_best_affine): the sform when its code is > 0,
// else the qform when its code is > 0, else the pixdim-only fallback (x flipped, centre at the origin).
// The affine maps voxel indices to RAS millimetres; fovea's geometry is LPS (docs/methods.md 1).
// Plain C++ (and zlib): no ITK here.
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "libresample/volume.hpp"

namespace fovea::io::nifti {

using Affine = std::array<std::array<double, 4>, 3>;  // rows of a 3x4 matrix: index -> millimetres

struct Header {
    bool gzipped = false, swapped = false;
    std::array<std::int64_t, 8> dim{};  // dim[0] axes, dim[1..7] sizes
    int datatype = 0, bitpix = 0, intent_code = 0;
    std::array<double, 8> pixdim{};
    double vox_offset = 0.0, scl_slope = 0.0, scl_inter = 0.0;
    int qform_code = 0, sform_code = 0;
    Affine qform{}, sform{};  // RAS; qform from the quaternion, qfac and pixdim
};

// The header's problem, worded for "FILE: <what>".
struct HeaderError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

bool is_nifti_path(const std::string& path);  // .nii or .nii.gz (any case)

// The first 348 bytes of `path` (through zlib for .nii.gz), every field checked; throws HeaderError.
Header read_header(const std::string& path);

// Whether the file can hold what the header declares (a .nii.gz at most deflate's 1032:1); empty if it can.
std::string data_problem(const std::string& path, const Header& h);

struct GeometryChoice {
    Geometry geometry;  // LPS
    std::string source;  // "sform", "qform" or "pixdim"
    std::vector<std::string> warnings;
};

// nibabel's choice, in LPS; a sheared sform falls back to the qform (with a warning) when there is one.
// Throws HeaderError when no usable grid is left.
GeometryChoice choose_geometry(const Header& h);

// scl_slope / scl_inter as nibabel applies them: none when the slope is 0 or not finite, or (1, 0).
bool has_scaling(const Header& h);

}  // namespace fovea::io::nifti
