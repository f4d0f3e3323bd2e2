// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Label maps resampled by signed-distance interpolation (docs/methods.md 4.8; shape-based interpolation,
// Raya & Udupa 1990, Herman et al. 1992, here with exact 3-D Euclidean distances in mm): every label's signed
// distance map (negative inside) is interpolated onto the output grid with an ordinary method, and each
// output voxel takes the label whose interpolated distance is least. The output holds only labels of the
// input, and shapes follow smooth surfaces across thick slices instead of nearest neighbour's staircases.
// (Interpolating each label's 0/1 indicator instead gives nearest neighbour back along a single axis:
// between two slices the two indicators cross exactly halfway.)
#include <cstdint>
#include <functional>
#include <vector>

#include "libresample/volume.hpp"

namespace fovea {

struct LabelCount {
    std::int64_t label = 0;
    std::size_t input_voxels = 0, output_voxels = 0;
};

struct LabelResampleResult {
    Volume volume;                  // label values (integers, as floats)
    std::vector<LabelCount> labels;  // ascending
};

// The distinct values of `v`, ascending; throws std::invalid_argument when one is not an integer (or not finite)
// or there are more than `max_labels`.
std::vector<std::int64_t> distinct_labels(const Volume& v, std::size_t max_labels);

// Euclidean distance in mm from every voxel centre to the nearest voxel where `feature` is nonzero (0 there),
// exact for any spacing (Felzenszwalb & Huttenlocher's separable transform); infinite where there is none.
std::vector<double> distance_to_mm(const Volume& grid, const std::vector<char>& feature);

// `resample` maps a volume on the input grid to one on the output grid (the tool's own method and grid); it
// runs once per label, on the whole volume (the frequency-domain methods reach everywhere). Ties go to the
// smaller label.
LabelResampleResult resample_labels(const Volume& labels, const std::function<Volume(const Volume&)>& resample,
                                    std::size_t max_labels = 1024);

}  // namespace fovea
