// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// A slice thickness per axis in mm, where the file records one (NRRD `thicknesses`, DICOM SliceThickness, a
// NIfTI's BIDS sidecar),
// travels in a volume's metadata under the key ITK's NRRD reader gives it. resample-iso and rotate-scaled
// --method auto read it as the slice profile (docs/methods.md 4.2); the NRRD writer writes it back, so a
// converted file keeps it. A step that puts the samples on another grid drops it: the profile of the
// input's slices does not describe the output's, and a later auto would undo the wrong one.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include "libresample/volume.hpp"

namespace fovea::io {

inline std::string slice_thickness_key(int axis) { return "NRRD_thicknesses[" + std::to_string(axis) + "]"; }

// The axis a metadata key holds the slice thickness of, if it is one.
inline std::optional<int> slice_thickness_axis(const std::string& key) {
    for (int a = 0; a < 3; ++a)
        if (key == slice_thickness_key(a)) return a;
    return std::nullopt;
}

inline bool is_slice_thickness_key(const std::string& key) { return slice_thickness_axis(key).has_value(); }

// The thickness along `axis`, if the metadata holds a finite one > 0.
inline std::optional<double> slice_thickness(const Metadata& metadata, int axis) {
    const auto it = metadata.find(slice_thickness_key(axis));
    if (it == metadata.end()) return std::nullopt;
    char* end = nullptr;
    const double t = std::strtod(it->second.c_str(), &end);
    if (end == it->second.c_str() || !std::isfinite(t) || t <= 0.0) return std::nullopt;
    return t;
}

inline void set_slice_thickness(Metadata& metadata, int axis, double mm) {
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", mm);  // reads back as the same double
    metadata[slice_thickness_key(axis)] = text;
}

inline void drop_slice_thickness(Metadata& metadata) {
    for (int a = 0; a < 3; ++a) metadata.erase(slice_thickness_key(a));
}

}  // namespace fovea::io
