// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// The spectrum-matched (Wiener) interpolator of resample-iso's --method auto,
// docs/methods.md 4.2: along an axis whose samples are coarse, the filter that
// minimises the expected squared error for the scan's own power spectrum P
// (measured along its finer axes, per mm) and the slice profile's transfer
// function B (a box of the slice thickness):
//   H(f) = P(f) B(f) / (sum_j P(f + j / s) B(f + j / s)^2 + N),
// the sum over the aliases that fall inside the output's band, s the input
// spacing, N a noise floor. H is 1 where P is zero outside the input's band
// and B = 1 (the sinc interpolator); past the input's Nyquist it weighs the
// spectrum's images, as a spatial kernel does, and where B < 1 it undoes the
// slice profile as far as the noise allows.
#include <functional>
#include <string>
#include <vector>

#include "libresample/fft_plan_cache.hpp"
#include "libresample/output_grid.hpp"
#include "libresample/volume.hpp"

namespace fovea {

// Mean periodogram of Hann-windowed beams along some axes, per physical frequency.
struct PowerSpectrum {
    double step_per_mm = 0.0;   // frequency of bin i: i * step_per_mm cycles/mm
    std::vector<double> power;  // up to the finest measured axis' Nyquist frequency
    double tail_exponent = -2.0;  // past the table: power.back() * (f / f_last)^tail_exponent
    double noise_floor = 0.0;     // mean power over the top 1/16 of the table
    std::vector<int> axes;        // the axes it was measured along
    std::size_t beams = 0;        // beams averaged (a subsample of large volumes)
    bool empty() const { return power.empty(); }
    double at(double cycles_per_mm) const;
};

// Along each of `axes` (each with >= 8 samples), every beam or an even subsample
// of them holding about `max_samples` samples in all. Plans come from `plans`.
PowerSpectrum measure_power_spectrum(const Volume& v, const std::vector<int>& axes, fft::PlanCache& plans,
                                     std::size_t max_samples = std::size_t(1) << 20);

// sin(pi x) / (pi x)
double normalised_sinc(double x);

// H at frequency f (cycles per input sample) along an axis of input spacing
// `spacing_mm`, for output samples `step` input samples apart (the model band
// is the output's: |f| <= 1 / (2 step)) and a box profile `width` input samples wide.
double spectrum_matched_response(double f, double spacing_mm, double step, double width, const PowerSpectrum& p,
                                 double noise);

// FrequencyOptions::gain for `map` with the engine's period (bins k / period),
// up to the output's Nyquist bin.
std::vector<double> spectrum_matched_gain(const AxisMap& map, std::size_t period, double spacing_mm, double width,
                                          const PowerSpectrum& p, double noise);

// What the filter needs along one axis: the spectrum, the axis' spacing, the profile width (input samples) and N.
struct SpectrumModel {
    PowerSpectrum power;
    double spacing_mm = 1.0;
    double width = 0.0;
    double noise = 0.0;
};
std::vector<double> spectrum_matched_gain(const AxisMap& map, std::size_t period, const SpectrumModel& model);

// The mean periodogram along the magnified axis itself (its coarse samples), as measure_power_spectrum's.
struct AxisPeriodogram {
    std::vector<double> power;  // bins 0..length/2, bin k at k / length cycles per sample
    std::size_t length = 0, beams = 0;
};
AxisPeriodogram measure_axis_periodogram(const Volume& v, int axis, fft::PlanCache& plans,
                                         std::size_t max_samples = std::size_t(1) << 20);

// How far the model is from the axis' own spectrum for a box profile `width` input samples wide: the variance of
// log(measured / predicted) over 0.05 < f < 0.48 cycles per sample and bins from 2 (past the window's main lobe
// around 0), predicted = sum_j P(f + j) B(f + j)^2 over the output band. Infinite with fewer than 2 usable bins.
double spectrum_misfit(const AxisPeriodogram& axis, double spacing_mm, double step, double width, const PowerSpectrum& p);

// Above this misfit the spectrum measured along the finer axes does not describe the magnified one, and --method
// auto falls back to sinc: a log-ratio RMS of 0.63, the predicted spectrum off by a factor of about 1.9 on average.
// On R6's 60 real cases the misfit at the thickness used is 0.008 to 0.23; on R5
// (cosines at other frequencies in-plane than through-plane) it is 15.9, on a 16-slice version of it 11.3.
constexpr double spectrum_model_misfit_limit = 0.4;

// The filter's smallest response over 0 <= f <= 1/4 cycle per input sample (half the input's Nyquist frequency).
// There a real scan's own spectrum dominates its aliases and H stays near 1 (0.86 to 1.16 on R6); a dip means the
// measured spectrum has gaps (lines) that the model takes for the object's, and auto falls back to sinc below this.
double spectrum_matched_low_band_minimum(double spacing_mm, double step, double width, const PowerSpectrum& p, double noise);
constexpr double spectrum_matched_low_band_limit = 0.5;

// The expected squared error, over all output positions, of reconstructing the model's samples (spectrum P, a box
// profile `width` input samples wide, outputs `step` input samples apart) with a filter of response h(f) (f in
// cycles per input sample, read up to the output's band), divided by the model's mean square (its mean included):
//   integral over |f| <= band of [S - 2 h B S + h^2 sum_j S(f + j) B(f + j)^2] df / integral of S df,
// S(f) = P(f / spacing) restricted to the band. It assumes stationary content, as the filter does; its square
// root is the relative RMS error --report predicts for each candidate, which the real-scan benchmark checks.
double predicted_relative_mse(const std::function<double(double)>& response, double spacing_mm, double step,
                              double width, const PowerSpectrum& p);

// The slice profile's width from the axis' own spectrum: the box width (in input samples, 0 to 1.5 in steps of
// 0.05) of least spectrum_misfit. Deterministic.
// plausible_low..high: the candidates that fit about as well, by a likelihood-ratio bound that treats the bins'
// log ratios as independent errors (all of them below 4 bins, or when none fits). It understates the uncertainty
// (the Hann window correlates neighbouring bins, and the estimate's bias towards thin profiles on thick slices is
// not in it), so it is a warning sign, not a confidence interval: on R6 it spans 0.15 to 0.4 samples on 5 of the
// 6 axes of 50 or more slices, 0.2 to 1 on shorter ones, and misses the true width on 10 of the 15 thick rows
// (docs/methods.md 4.2).
struct ProfileEstimate {
    double width = 0.0;                 // input samples
    std::vector<double> widths, misfit; // every candidate
    std::size_t bins = 0;               // of the axis' periodogram that the best candidate's misfit compares
    double plausible_low = 0.0, plausible_high = 0.0;
};
ProfileEstimate estimate_slice_width(const AxisPeriodogram& axis, double spacing_mm, double step, const PowerSpectrum& p);

}  // namespace fovea
