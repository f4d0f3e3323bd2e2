// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Separable resampling of a volume onto a grid of the same direction
// (resample-iso): one 1-D operator per changed axis, frequency-domain or a
// spatial kernel. Axes whose map is the identity are not touched.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "libresample/fft_plan_cache.hpp"
#include "libresample/frequency_axis.hpp"
#include "libresample/kernels.hpp"
#include "libresample/output_grid.hpp"

namespace fovea {

struct SeparableOptions {
    std::string method = "freq";  // freq | nearest | linear | cubic | lanczos | bspline3
    double a = -0.5;              // cubic
    int radius = 3;               // lanczos
    Boundary boundary = Boundary::mirror;
    std::optional<SpectralWindow> window;  // freq; empty = default_spectral_window per axis
    FftPath fft = FftPath::automatic;
    // freq: per-axis FrequencyOptions::gain (the spectrum-matched filter of --method auto); empty = the window.
    std::array<std::vector<double>, 3> gain;
};

// What was done along one axis, for reports.
struct AxisStep {
    int axis = 0;
    std::size_t input_size = 0, output_size = 0;
    double magnification = 1.0;
    std::string operation;  // "fftw", "chirpz" or the kernel spec
    std::string window;     // freq only
    std::size_t transform_length = 0;  // freq: L or the chirp-z length
};

struct SeparableResult {
    Volume volume;
    std::vector<AxisStep> steps;
};

// Kernel for a spatial method name; throws std::invalid_argument.
Kernel kernel_for_method(const SeparableOptions& options);

// plans: single-threaded plans (threads = 1); `threads` workers run batches of beams.
SeparableResult resample_separable(const Volume& input, const ResampleGrid& grid, const SeparableOptions& options,
                                   fft::PlanCache& plans, int threads);
// The same, with the input given up: its samples are freed once the first axis has read them, so the peak
// holds the input and one intermediate, or two intermediates, never the input and the output
// (512 x 512 x 120 -> 0.7 mm: 1.38x -> docs/benchmarks_io.md of what input and output need).
SeparableResult resample_separable(Volume&& input, const ResampleGrid& grid, const SeparableOptions& options,
                                   fft::PlanCache& plans, int threads);

// RMS over beams of (last - first sample) along `axis`, relative to the RMS
// difference of neighbouring samples: about 1 for data that continue
// periodically, large where a periodic boundary puts a jump.
double end_to_end_jump(const Volume& v, int axis);

}  // namespace fovea
