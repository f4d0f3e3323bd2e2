// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/separable_resample.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "libresample/spatial_axis.hpp"

namespace fovea {

Kernel kernel_for_method(const SeparableOptions& o) {
    Kernel k = parse_kernel(o.method);
    k.a = o.a;
    k.radius = o.radius;
    return k;
}

namespace {

// `owned`: the caller's input, given up: freed as soon as the first axis has read it.
SeparableResult resample_axes(const Volume& input, Volume* owned, const ResampleGrid& grid, const SeparableOptions& options,
                              fft::PlanCache& plans, int threads) {
    const bool frequency = options.method == "freq";
    const std::optional<Kernel> kernel = frequency ? std::nullopt : std::optional<Kernel>(kernel_for_method(options));

    // Shrinking axes first, then the smallest magnifications: intermediates stay small.
    std::array<int, 3> order{0, 1, 2};
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
        return double(grid.axes[a].output_size) / double(grid.axes[a].input_size) <
               double(grid.axes[b].output_size) / double(grid.axes[b].input_size);
    });

    SeparableResult result;
    const Volume* current = &input;
    Volume stage;
    for (int axis : order) {
        const AxisMap& map = grid.axes[axis];
        if (map.identity()) continue;
        AxisStep step{axis, map.input_size, map.output_size, map.magnification(), "", "", 0};
        Volume next;
        if (frequency) {
            FrequencyOptions fo;
            fo.boundary = options.boundary;
            fo.window = options.window.value_or(default_spectral_window(map.magnification()));
            fo.path = options.fft;
            fo.gain = options.gain[axis];
            const FrequencyAxisResampler op(map, fo, plans);
            step.operation = op.uses_chirpz() ? "chirpz" : op.uses_dct() ? "fftw-dct" : "fftw";
            step.window = fo.gain.empty() ? spectral_window_name(fo.window) : "spectrum-matched";
            step.transform_length = op.evaluation_length();
            next = apply_along_axis(*current, axis, op, threads);
        } else {
            const SpatialAxisResampler op(map, *kernel);
            step.operation = kernel->spec();
            next = apply_along_axis(*current, axis, op, threads);
        }
        stage = std::move(next);
        current = &stage;
        if (owned) {
            *owned = Volume();
            owned = nullptr;
        }
        result.steps.push_back(step);
    }
    // Not `c ? input : std::move(stage)`: that is a const prvalue, so it was copy-assigned
    // (the whole output copied into fresh pages: 40 ms of R5's 100 ms).
    if (current == &input)
        result.volume = owned ? std::move(*owned) : input;
    else
        result.volume = std::move(stage);
    result.volume.geometry = grid.output;
    return result;
}

}  // namespace

SeparableResult resample_separable(const Volume& input, const ResampleGrid& grid, const SeparableOptions& options,
                                   fft::PlanCache& plans, int threads) {
    return resample_axes(input, nullptr, grid, options, plans, threads);
}

SeparableResult resample_separable(Volume&& input, const ResampleGrid& grid, const SeparableOptions& options,
                                   fft::PlanCache& plans, int threads) {
    Volume& owned = input;
    return resample_axes(owned, &owned, grid, options, plans, threads);
}

double end_to_end_jump(const Volume& v, int axis) {
    const Index3& n = v.size();
    if (n[axis] < 3) return 0.0;
    const std::size_t stride = axis == 0 ? 1 : axis == 1 ? n[0] : n[0] * n[1];
    double ends = 0.0, neighbours = 0.0;
    std::size_t beams = 0;
    Index3 i{};
    const int u = axis == 0 ? 1 : 0, w = axis == 2 ? 1 : 2;
    for (i[w] = 0; i[w] < n[w]; ++i[w])
        for (i[u] = 0; i[u] < n[u]; ++i[u]) {
            Index3 start = i;
            start[axis] = 0;
            const float* beam = v.samples.data() + v.linear_index(start[0], start[1], start[2]);
            const double jump = double(beam[(n[axis] - 1) * stride]) - double(beam[0]);
            ends += jump * jump;
            for (std::size_t t = 0; t + 1 < n[axis]; ++t) {
                const double d = double(beam[(t + 1) * stride]) - double(beam[t * stride]);
                neighbours += d * d;
            }
            ++beams;
        }
    const double typical = std::sqrt(neighbours / double(beams * (n[axis] - 1)));
    const double end = std::sqrt(ends / double(beams));
    return typical > 0.0 ? end / typical : (end > 0.0 ? 1e9 : 0.0);
}

}  // namespace fovea
