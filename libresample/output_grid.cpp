// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/output_grid.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace fovea {
namespace {

template <class T>
Vec3 per_axis(const std::vector<T>& values, const char* name) {
    if (values.size() == 1) return {double(values[0]), double(values[0]), double(values[0])};
    if (values.size() == 3) return {double(values[0]), double(values[1]), double(values[2])};
    throw std::invalid_argument(std::string(name) + ": expected 1 or 3 values");
}

std::size_t rounded_size(double n) {
    if (!(n < 1e12)) throw std::invalid_argument("output size is absurdly large");
    return std::max<std::size_t>(1, std::size_t(std::llround(n)));
}

}  // namespace

bool same_direction(const Mat3& a, const Mat3& b) {
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
            if (std::abs(a[r][c] - b[r][c]) > 1e-6) return false;
    return true;
}

ResampleGrid plan_output_grid(const Geometry& in, const GridRequest& request) {
    const int given = int(!request.spacing.empty()) + int(!request.factor.empty()) + int(!request.size.empty()) +
                      int(request.like.has_value());
    if (given > 1) throw std::invalid_argument("give at most one of spacing, factor, size and like");

    ResampleGrid grid;
    Geometry& out = grid.output;
    out.direction = in.direction;
    if (request.like) {
        if (!same_direction(request.like->direction, in.direction))
            throw std::invalid_argument("the reference grid's direction differs from the input's: resampling along index "
                                        "axes cannot rotate (use rotate-scaled)");
        out = *request.like;
    } else {
        Vec3 spacing{};
        if (!request.spacing.empty()) {
            spacing = per_axis(request.spacing, "spacing");
        } else if (!request.factor.empty()) {
            const Vec3 f = per_axis(request.factor, "factor");
            for (int a = 0; a < 3; ++a) {
                if (!(f[a] > 0.0) || !std::isfinite(f[a])) throw std::invalid_argument("factor: must be > 0");
                spacing[a] = in.spacing[a] / f[a];
            }
        } else if (!request.size.empty()) {
            const Vec3 n = per_axis(request.size, "size");
            for (int a = 0; a < 3; ++a) {
                if (!(n[a] >= 1.0)) throw std::invalid_argument("size: must be >= 1");
                spacing[a] = double(in.size[a]) * in.spacing[a] / n[a];
            }
        } else {
            const double finest = std::min({in.spacing[0], in.spacing[1], in.spacing[2]});
            spacing = {finest, finest, finest};
        }
        for (int a = 0; a < 3; ++a) {
            if (!(spacing[a] > 0.0) || !std::isfinite(spacing[a])) throw std::invalid_argument("spacing: must be > 0");
            out.spacing[a] = spacing[a];
            out.size[a] = request.size.empty() ? rounded_size(double(in.size[a]) * in.spacing[a] / spacing[a])
                                               : std::size_t(per_axis(request.size, "size")[a]);
        }
        // Same centre of the field of view (or the same first sample), in index coordinates of the input.
        Vec3 shift_index{};
        for (int a = 0; a < 3; ++a)
            shift_index[a] = request.anchor == GridAnchor::centre
                                 ? 0.5 * (double(in.size[a] - 1) * in.spacing[a] - double(out.size[a] - 1) * out.spacing[a]) / in.spacing[a]
                                 : 0.0;
        out.origin = in.index_to_physical(shift_index);
    }
    // Output index j along axis a maps to input continuous index first + j step.
    const Vec3 first = in.physical_to_index(out.origin);
    for (int a = 0; a < 3; ++a) {
        AxisMap& m = grid.axes[a];
        m.input_size = in.size[a];
        m.output_size = out.size[a];
        m.step = out.spacing[a] / in.spacing[a];
        m.first = std::abs(first[a]) < 1e-9 ? 0.0 : first[a];
        if (std::abs(m.step - 1.0) < 1e-12) m.step = 1.0;
        if (m.identity()) out.spacing[a] = in.spacing[a];
    }
    if (const std::string problem = geometry_problem(out); !problem.empty())
        throw std::invalid_argument("output grid: " + problem);
    return grid;
}

}  // namespace fovea
