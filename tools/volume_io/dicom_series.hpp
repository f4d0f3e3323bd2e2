// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// DICOM series (a folder as the input) through ITK's GDCM IO, with fovea's own geometry: slices sorted by
// their position along the slice normal (ImagePositionPatient on the normal of ImageOrientationPatient),
// never by file name or InstanceNumber; refused with one line when the series is not one regular grid
// (mixed sizes or orientations, a missing slice or uneven spacing, a gantry tilt, multi-frame files). DICOM
// patient coordinates are LPS, as fovea's are. ITK stays in the .cpp.
#include <string>
#include <vector>

#include "libresample/volume.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea::io::dicom {

struct SeriesSummary {
    std::string uid, description;
    std::size_t files = 0;
};

// The series in `folder` (not its subfolders), by SeriesInstanceUID; empty when it holds none.
std::vector<SeriesSummary> list_series(const std::string& folder);

struct Series {
    std::vector<std::string> files;  // sorted along the slice normal
    Geometry geometry;
    double slice_thickness = 0.0;  // SliceThickness (0018,0050), 0 when absent
    std::string uid, description;
    PixelType pixel_type = PixelType::int16;  // as ITK's GDCM reader gives it (float when the rescale is not integer)
    std::vector<std::string> warnings;        // about the series, for the tool to pass on
};

// The series to read: the only one, or `uid` (from --series) among several; throws InputError naming the
// folder and the problem (listing the series when there are several and none is chosen).
Series open_series(const std::string& folder, const std::string& uid);

// The series' samples (RescaleSlope and RescaleIntercept applied) into `out` (geometry.voxel_count() floats).
void read_series(const std::string& folder, const Series& s, float* out);

}  // namespace fovea::io::dicom
