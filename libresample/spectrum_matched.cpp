// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/spectrum_matched.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "libresample/aligned_allocator.hpp"

namespace fovea {
namespace {

constexpr double pi = 3.14159265358979323846;

std::size_t axis_stride(const Index3& n, int axis) { return axis == 0 ? 1 : axis == 1 ? n[0] : n[0] * n[1]; }

// Mean |DFT|^2 / sum(w^2) of Hann-windowed beams along `axis` (bins 0..n/2), over
// every `every`-th beam; `beams` says how many were averaged.
std::vector<double> mean_periodogram(const Volume& v, int axis, fft::PlanCache& plans, std::size_t max_samples,
                                     std::size_t& beams) {
    const Index3& n = v.size();
    const std::size_t len = n[axis], stride = axis_stride(n, axis);
    const std::size_t total_beams = v.samples.size() / len;
    const std::size_t every = std::max<std::size_t>(1, (total_beams * len + max_samples - 1) / max_samples);
    std::vector<double> window(len);
    double window_power = 0.0;
    for (std::size_t t = 0; t < len; ++t) {
        window[t] = 0.5 - 0.5 * std::cos(2.0 * pi * double(t) / double(len - 1));
        window_power += window[t] * window[t];
    }
    const fft::Plan& plan = plans.r2c({{{std::ptrdiff_t(len), 1, 1}}, {}});
    AlignedVector<float> beam(len);
    fft::ComplexVector spectrum(len / 2 + 1);
    std::vector<double> power(len / 2 + 1, 0.0);
    const int u = axis == 0 ? 1 : 0, w = axis == 2 ? 1 : 2;
    beams = 0;
    std::size_t index = 0;
    Index3 i{};
    for (i[w] = 0; i[w] < n[w]; ++i[w])
        for (i[u] = 0; i[u] < n[u]; ++i[u], ++index) {
            if (index % every) continue;
            Index3 start = i;
            start[axis] = 0;
            const float* src = v.samples.data() + v.linear_index(start[0], start[1], start[2]);
            for (std::size_t t = 0; t < len; ++t) beam[t] = float(window[t] * double(src[t * stride]));
            plan.execute(beam.data(), spectrum.data());
            for (std::size_t k = 0; k < power.size(); ++k) power[k] += double(std::norm(spectrum[k]));
            ++beams;
        }
    for (double& p : power) p /= double(beams) * window_power;
    return power;
}

// Least-squares slope of log p against log f over the upper 70 % of the bins (p > 0).
double tail_slope(const std::vector<double>& power) {
    const std::size_t last = power.size() - 1;
    double sx = 0, sy = 0, sxx = 0, sxy = 0, count = 0;
    for (std::size_t k = std::max<std::size_t>(1, std::size_t(0.3 * double(last)) + 1); k <= last; ++k) {
        if (!(power[k] > 0.0)) continue;
        const double x = std::log(double(k)), y = std::log(power[k]);
        sx += x, sy += y, sxx += x * x, sxy += x * y, count += 1;
    }
    if (count < 2 || sxx * count - sx * sx <= 0.0) return -2.0;
    return std::clamp((count * sxy - sx * sy) / (count * sxx - sx * sx), -8.0, 0.0);
}

// One axis' periodogram at a physical frequency, its power-law tail past its Nyquist.
double axis_power_at(const std::vector<double>& power, double bin_per_mm, double exponent, double f) {
    const double x = f / bin_per_mm;
    const double last = double(power.size() - 1);
    if (x >= last) return power.back() * std::pow(x / last, exponent);
    const std::size_t k = std::size_t(x);
    const double t = x - double(k);
    return power[k] * (1.0 - t) + power[k + 1] * t;
}

}  // namespace

double PowerSpectrum::at(double cycles_per_mm) const {
    return axis_power_at(power, step_per_mm, tail_exponent, std::abs(cycles_per_mm));
}

PowerSpectrum measure_power_spectrum(const Volume& v, const std::vector<int>& axes, fft::PlanCache& plans,
                                     std::size_t max_samples) {
    PowerSpectrum out;
    struct Measured {
        std::vector<double> power;
        double bin_per_mm, exponent;
    };
    std::vector<Measured> measured;
    double step = std::numeric_limits<double>::infinity(), top = 0.0;
    for (int a : axes) {
        const std::size_t len = v.size()[a];
        if (len < 8) continue;
        std::size_t beams = 0;
        Measured m{mean_periodogram(v, a, plans, max_samples / axes.size(), beams), 0.0, 0.0};
        m.bin_per_mm = 1.0 / (double(len) * v.geometry.spacing[a]);
        m.exponent = tail_slope(m.power);
        step = std::min(step, m.bin_per_mm);
        top = std::max(top, 0.5 / v.geometry.spacing[a]);
        out.beams += beams;
        out.axes.push_back(a);
        measured.push_back(std::move(m));
    }
    if (measured.empty()) return out;
    out.step_per_mm = step;
    const std::size_t bins = std::size_t(std::floor(top / step + 1e-9)) + 1;
    out.power.assign(bins, 0.0);
    double exponent = 0.0;
    for (const Measured& m : measured) {
        for (std::size_t i = 0; i < bins; ++i) out.power[i] += axis_power_at(m.power, m.bin_per_mm, m.exponent, double(i) * step);
        exponent += m.exponent;
    }
    for (double& p : out.power) p /= double(measured.size());
    out.tail_exponent = exponent / double(measured.size());
    const std::size_t tail = std::max<std::size_t>(2, bins / 32);
    for (std::size_t i = bins - tail; i < bins; ++i) out.noise_floor += out.power[i];
    out.noise_floor /= double(tail);
    return out;
}

double normalised_sinc(double x) {
    if (std::abs(x) < 1e-8) return 1.0;
    return std::sin(pi * x) / (pi * x);
}

namespace {

// sum_j P((f + j) / s) B(f + j)^2 over |f + j| <= band.
double aliased_power(double f, double spacing_mm, double band, double width, const PowerSpectrum& p) {
    double sum = 0.0;
    const long first = long(std::ceil(-band - f - 1e-12)), last = long(std::floor(band - f + 1e-12));
    for (long j = first; j <= last; ++j) {
        const double g = f + double(j);
        const double b = normalised_sinc(width * g);
        sum += p.at(g / spacing_mm) * b * b;
    }
    return sum;
}

}  // namespace

double spectrum_matched_response(double f, double spacing_mm, double step, double width, const PowerSpectrum& p,
                                 double noise) {
    const double band = 0.5 / step;
    if (std::abs(f) > band + 1e-12) return 0.0;
    const double denominator = aliased_power(f, spacing_mm, band, width, p) + noise;
    if (!(denominator > 0.0)) return 0.0;
    return p.at(f / spacing_mm) * normalised_sinc(width * f) / denominator;
}

std::vector<double> spectrum_matched_gain(const AxisMap& map, std::size_t period, const SpectrumModel& model) {
    return spectrum_matched_gain(map, period, model.spacing_mm, model.width, model.power, model.noise);
}

double spectrum_matched_low_band_minimum(double spacing_mm, double step, double width, const PowerSpectrum& p, double noise) {
    double lowest = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= 64; ++i)
        lowest = std::min(lowest, spectrum_matched_response(0.25 * double(i) / 64.0, spacing_mm, step, width, p, noise));
    return lowest;
}

std::vector<double> spectrum_matched_gain(const AxisMap& map, std::size_t period, double spacing_mm, double width,
                                          const PowerSpectrum& p, double noise) {
    const double top_bin = double(period) / (2.0 * map.step);
    std::vector<double> gain(std::size_t(std::floor(top_bin + 1e-9)) + 1);
    for (std::size_t k = 0; k < gain.size(); ++k)
        gain[k] = spectrum_matched_response(double(k) / double(period), spacing_mm, map.step, width, p, noise);
    return gain;
}

AxisPeriodogram measure_axis_periodogram(const Volume& v, int axis, fft::PlanCache& plans, std::size_t max_samples) {
    AxisPeriodogram out;
    out.length = v.size()[axis];
    if (out.length < 8) throw std::invalid_argument("axis periodogram: the axis has fewer than 8 samples");
    out.power = mean_periodogram(v, axis, plans, max_samples, out.beams);
    return out;
}

namespace {

struct Misfit {
    double variance = std::numeric_limits<double>::infinity();
    std::size_t bins = 0;
};

Misfit log_ratio_misfit(const AxisPeriodogram& axis, double spacing_mm, double step, double width, const PowerSpectrum& p) {
    const double band = 0.5 / step;
    double sum = 0.0, sum_sq = 0.0;
    Misfit out;
    // From bin 2: bins 0 and 1 lie in the Hann window's main lobe around 0, where each beam's mean (a real
    // scan's largest component by far) leaks in with a quarter of its power. On a short axis (under 40 slices)
    // bin 1 is past 0.05 and read as the object's: it made point samples of a 1 mm MR template at 6 and 8 mm
    // look like thick slices (docs/methods.md 4.2).
    for (std::size_t k = 2; k < axis.power.size(); ++k) {
        const double f = double(k) / double(axis.length);
        if (!(f > 0.05 && f < 0.48 && axis.power[k] > 0.0)) continue;
        const double predicted = aliased_power(f, spacing_mm, band, width, p);
        if (!(predicted > 0.0)) continue;
        const double r = std::log(axis.power[k]) - std::log(predicted);
        sum += r, sum_sq += r * r, ++out.bins;
    }
    if (out.bins < 2) return out;
    const double mean = sum / double(out.bins), variance = sum_sq / double(out.bins) - mean * mean;
    // Rounding can take it just below 0; an infinite bin makes it NaN, which must not read as a perfect fit.
    out.variance = variance >= 0.0 ? variance : variance < 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
    return out;
}

}  // namespace

double spectrum_misfit(const AxisPeriodogram& axis, double spacing_mm, double step, double width, const PowerSpectrum& p) {
    return log_ratio_misfit(axis, spacing_mm, step, width, p).variance;
}

double predicted_relative_mse(const std::function<double(double)>& response, double spacing_mm, double step,
                              double width, const PowerSpectrum& p) {
    if (p.empty()) return std::numeric_limits<double>::quiet_NaN();
    // On the spectrum's own bins, so the mean (spread over bins 0 and 1 by the Hann window) is summed as measured;
    // f and -f together, bin 0 once.
    const double band = 0.5 / step, df = p.step_per_mm * spacing_mm;
    double error = 0.0, power = 0.0;
    for (std::size_t i = 0; double(i) * df <= band + 1e-12; ++i) {
        const double f = double(i) * df, weight = i == 0 ? 1.0 : 2.0;
        const double s = p.at(f / spacing_mm), b = normalised_sinc(width * f), h = response(f);
        error += weight * (s - 2.0 * h * b * s + h * h * aliased_power(f, spacing_mm, band, width, p));
        power += weight * s;
    }
    return power > 0.0 ? std::max(0.0, error) / power : std::numeric_limits<double>::quiet_NaN();
}

ProfileEstimate estimate_slice_width(const AxisPeriodogram& axis, double spacing_mm, double step, const PowerSpectrum& p) {
    ProfileEstimate out;
    double best = std::numeric_limits<double>::infinity();
    for (int c = 0; c <= 30; ++c) {
        const double width = double(c) / 20.0;
        const Misfit m = log_ratio_misfit(axis, spacing_mm, step, width, p);
        out.widths.push_back(width);
        out.misfit.push_back(m.variance);
        if (m.variance < best) best = m.variance, out.width = width, out.bins = m.bins;
    }
    out.plausible_low = out.widths.front();
    out.plausible_high = out.widths.back();
    // Below 4 bins the fit (a free level and a width) has fewer than 2 degrees of freedom left, and a small
    // misfit says nothing: every candidate stays plausible, as when none fits at all.
    if (!std::isfinite(best) || out.bins < 4) return out;
    // A likelihood-ratio bound, as if the bins' log ratios were independent Gaussian errors of unknown variance:
    // (bins / 2) ln(misfit / least) <= 1.92, half the 95 % point of chi-square with one degree of freedom.
    const double bound = best * std::exp(2.0 * 1.92 / double(out.bins));
    out.plausible_low = out.plausible_high = out.width;
    for (std::size_t c = 0; c < out.widths.size(); ++c)
        if (out.misfit[c] <= bound) {
            out.plausible_low = std::min(out.plausible_low, out.widths[c]);
            out.plausible_high = std::max(out.plausible_high, out.widths[c]);
        }
    return out;
}

}  // namespace fovea
