// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// The output grid of a separable resampling, computed before any work
// (docs/methods.md 1): it is data, printable and testable alone.
#include <array>
#include <optional>
#include <vector>

#include "libresample/volume.hpp"

namespace fovea {

enum class GridAnchor { centre, first_sample };

// At most one of spacing / factor / size / like; none = isotropic at the
// smallest input spacing. Lists hold 1 value (all axes) or 3.
struct GridRequest {
    std::vector<double> spacing;
    std::vector<double> factor;
    std::vector<int> size;
    std::optional<Geometry> like;
    GridAnchor anchor = GridAnchor::centre;
};

// Output sample j of an axis sits at continuous input index first + j * step.
struct AxisMap {
    std::size_t input_size = 1;
    std::size_t output_size = 1;
    double first = 0.0;
    double step = 1.0;
    bool identity() const { return input_size == output_size && first == 0.0 && step == 1.0; }
    double magnification() const { return 1.0 / step; }
};

struct ResampleGrid {
    Geometry output;
    std::array<AxisMap, 3> axes;
};

// Default grid (docs/methods.md 1): exactly the requested spacing, size
// round(n s / s') (at least 1), centred on the input's field-of-view centre;
// first_sample keeps the input origin instead. Axes whose spacing and size do
// not change are identities. `like` must share the input's direction (a
// rotation is rotate-scaled's job). Throws std::invalid_argument.
ResampleGrid plan_output_grid(const Geometry& input, const GridRequest& request);
// Direction matrices equal to 1e-6 per entry (what --like requires of its reference).
bool same_direction(const Mat3& a, const Mat3& b);

}  // namespace fovea
