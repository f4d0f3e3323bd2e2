// SPDX-License-Identifier: GPL-3.0-or-later
// The spectrum-matched filter of resample-iso --method auto (docs/methods.md 4.2): it is the sinc interpolator
// where the spectrum says the data are band-limited point samples, exact on band-limited volumes, finds a
// known slice profile, and is deterministic.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <utility>
#include <vector>

#include "libresample/separable_resample.hpp"
#include "libresample/spectrum_matched.hpp"
#include "tools/spectrum_model_choice.hpp"

using namespace fovea;

namespace {

constexpr double pi = 3.14159265358979323846;

double max_abs_difference(const Volume& a, const Volume& b) {
    double d = 0.0;
    for (std::size_t i = 0; i < a.samples.size(); ++i) d = std::max(d, std::abs(double(a.samples[i]) - double(b.samples[i])));
    return d;
}

double max_abs(const Volume& a) {
    double m = 0.0;
    for (float v : a.samples) m = std::max(m, std::abs(double(v)));
    return m;
}

// A flat spectrum inside |f| <= band (cycles/mm), zero outside, tabulated finely up to `top`.
PowerSpectrum flat_band(double band, double top) {
    PowerSpectrum p;
    p.step_per_mm = 1.0 / 4096.0;
    const std::size_t bins = std::size_t(top / p.step_per_mm) + 1;
    for (std::size_t i = 0; i < bins; ++i) p.power.push_back(double(i) * p.step_per_mm <= band + 1e-12 ? 1.0 : 0.0);
    p.tail_exponent = -8.0;
    return p;
}

// Beams along z: a few DCT basis functions of the mirror extension (exactly band-limited for it) in every axis.
Volume band_limited(const Index3& n, const Vec3& spacing, const std::vector<std::array<int, 3>>& modes) {
    Geometry g;
    g.size = n;
    g.spacing = spacing;
    Volume v(g);
    for (std::size_t k = 0; k < n[2]; ++k)
        for (std::size_t j = 0; j < n[1]; ++j)
            for (std::size_t i = 0; i < n[0]; ++i) {
                double s = 0.0, amplitude = 1.0;
                for (const auto& m : modes) {
                    s += amplitude * std::cos(pi * m[0] * (double(i) + 0.5) / double(n[0])) *
                         std::cos(pi * m[1] * (double(j) + 0.5) / double(n[1])) *
                         std::cos(pi * m[2] * (double(k) + 0.5) / double(n[2]));
                    amplitude *= 0.7;
                }
                v.at(i, j, k) = float(s);
            }
    return v;
}

ResampleGrid magnify_z(const Geometry& g, double factor) {
    GridRequest r;
    r.factor = {1.0, 1.0, factor};
    return plan_output_grid(g, r);
}

// A uniform number in (0, 1) from mt19937's own output, which the standard fixes (its distributions it does
// not): the test fields draw the same numbers with every standard library (std::log and std::cos may still
// round differently, far below the tests' margins).
double open_unit_interval(std::mt19937& rng) { return (double(rng()) + 0.5) / 4294967296.0; }

// A Gaussian random field with an isotropic, smooth spectrum falling off like a scan's: white noise blurred by
// Gaussians of 0.7, 2 and 5 samples (each separable and isotropic; periodic, so the field is stationary), summed
// with weights that make the coarse scales dominate. Its mean periodogram over a few thousand beams is smooth,
// unlike that of a sum of a few hundred plane waves (lines), which the estimate reads differently with every seed.
std::vector<double> smooth_isotropic_field(std::size_t nx, std::size_t ny, std::size_t nz, unsigned seed = 11) {
    std::mt19937 rng(seed);
    const auto uniform = [&] { return open_unit_interval(rng); };  // Box-Muller below
    const std::array<std::size_t, 3> n{nx, ny, nz};
    std::vector<double> field(nx * ny * nz, 0.0);
    for (const auto& [sigma, weight] : {std::pair{0.7, 1.0}, std::pair{2.0, 4.0}, std::pair{5.0, 12.0}}) {
        std::vector<double> v(field.size());
        for (double& x : v) x = std::sqrt(-2.0 * std::log(uniform())) * std::cos(2.0 * pi * uniform());
        const int radius = int(std::ceil(3.0 * sigma));
        std::vector<double> kernel;
        double total = 0.0;
        for (int o = -radius; o <= radius; ++o) total += kernel.emplace_back(std::exp(-0.5 * o * o / (sigma * sigma)));
        for (double& c : kernel) c /= total;
        const std::array<std::size_t, 3> stride{1, nx, nx * ny};
        for (int axis = 0; axis < 3; ++axis) {
            std::vector<double> out(v.size(), 0.0);
            const long len = long(n[axis]);
            for (std::size_t i = 0; i < v.size(); ++i) {
                const long at = long(i / stride[axis] % n[axis]);
                const std::size_t base = i - std::size_t(at) * stride[axis];
                for (int o = -radius; o <= radius; ++o)
                    out[i] += kernel[std::size_t(o + radius)] * v[base + std::size_t(((at + o) % len + len) % len) * stride[axis]];
            }
            v.swap(out);
        }
        for (std::size_t i = 0; i < field.size(); ++i) field[i] += weight * v[i];
    }
    return field;
}

// Every k-th slice of a fine field (nx x ny x slices*k at 1 mm) as point samples `k` mm apart.
Volume point_samples(const std::vector<double>& fine, std::size_t nx, std::size_t ny, std::size_t slices, std::size_t k) {
    Geometry g;
    g.size = {nx, ny, slices};
    g.spacing = {1.0, 1.0, double(k)};
    Volume v(g);
    for (std::size_t c = 0; c < slices; ++c)
        for (std::size_t i = 0; i < nx * ny; ++i) v.samples[c * nx * ny + i] = float(fine[c * k * nx * ny + i]);
    return v;
}

}  // namespace

TEST_CASE("the spectrum-matched filter is the sinc interpolator for band-limited point samples", "[resample][auto]") {
    // Coarse spacing 4 mm, magnified 4x: the coarse Nyquist band is |f| <= 1/8 per mm. With P flat inside it and zero
    // outside, and B = 1, H = P / (sum of aliases) = 1 below the Nyquist bin, 1/2 at it (its alias has the same
    // power) and 0 past it: exactly the weights of freq --window none.
    const PowerSpectrum p = flat_band(0.125, 0.5);
    for (double factor : {4.0, 2.5}) {
        const Volume coarse = band_limited({6, 5, 32}, {1.0, 1.0, 4.0}, {{0, 0, 3}, {1, 2, 9}, {2, 1, 15}});
        const ResampleGrid grid = magnify_z(coarse.geometry, factor);
        const AxisMap& map = grid.axes[2];
        const std::size_t period = frequency_period(map.input_size, Boundary::mirror);
        const std::vector<double> gain = spectrum_matched_gain(map, period, 4.0, 0.0, p, 0.0);
        REQUIRE(gain.size() > period / 2 + 1);  // past the input's Nyquist, up to the output's
        for (std::size_t k = 0; k < gain.size(); ++k) {
            INFO("bin " << k << " of period " << period);
            if (k < period / 2) CHECK(gain[k] == Approx(1.0).margin(1e-12));
            else if (k == period / 2) CHECK(gain[k] == Approx(0.5).margin(1e-12));
            else CHECK(gain[k] == Approx(0.0).margin(1e-12));
        }
        fft::PlanCache plans(1);
        SeparableOptions sinc;
        sinc.window = SpectralWindow::none;
        SeparableOptions matched = sinc;
        matched.gain[2] = gain;
        const Volume a = resample_separable(coarse, grid, sinc, plans, 2).volume;
        const Volume b = resample_separable(coarse, grid, matched, plans, 2).volume;
        // Same bins, same weights; float rounding of a sum of O(P) terms of magnitude <= max |x|.
        INFO("factor " << factor);
        CHECK(max_abs_difference(a, b) <= 1e-5 * max_abs(a));
    }
}

TEST_CASE("the spectrum-matched filter of auto stays exact on band-limited volumes", "[resample][auto]") {
    // In-plane 1 mm, slices 3 mm, magnified 3x along z; every mode below the coarse Nyquist (1/6 per mm) in every
    // axis, so freq (sinc) is exact. The measured spectrum leaks (Hann side lobes) and the noise floor is not 0, so H
    // is not exactly 1: the error is bounded by sum over modes of a_c (|1 - H(f_c)| + sum_j |H(f_c + j)|), computed
    // here from the filter itself, plus float rounding.
    const Index3 n{48, 40, 24};
    const std::vector<std::array<int, 3>> modes{{0, 0, 0}, {3, 2, 4}, {5, 7, 9}, {11, 4, 13}};
    const Volume coarse = band_limited(n, {1.0, 1.0, 3.0}, modes);
    const ResampleGrid grid = magnify_z(coarse.geometry, 3.0);
    fft::PlanCache plans(1);
    const PowerSpectrum p = measure_power_spectrum(coarse, {0, 1}, plans);
    const double noise = 0.1 * p.noise_floor;
    SeparableOptions sinc;
    sinc.window = SpectralWindow::none;
    SeparableOptions matched = sinc;
    const AxisMap& map = grid.axes[2];
    matched.gain[2] = spectrum_matched_gain(map, frequency_period(map.input_size, Boundary::mirror), 3.0, 0.0, p, noise);
    const Volume exact = resample_separable(coarse, grid, sinc, plans, 2).volume;
    const Volume got = resample_separable(coarse, grid, matched, plans, 2).volume;
    double bound = 0.0, amplitude = 1.0;
    for (const auto& m : modes) {
        const double f = double(m[2]) / (2.0 * double(n[2]));  // cycles per coarse sample
        double e = std::abs(1.0 - spectrum_matched_response(f, 3.0, map.step, 0.0, p, noise));
        for (int j = -1; j <= 1; j += 2)
            for (double image : {double(j) + f, double(j) - f}) e += std::abs(spectrum_matched_response(image, 3.0, map.step, 0.0, p, noise));
        bound += amplitude * e;
        amplitude *= 0.7;
    }
    INFO("bound " << bound);
    CHECK(bound < 0.05);  // the filter is close to sinc here at all, else the check below says little
    CHECK(max_abs_difference(got, exact) <= bound + 1e-5 * max_abs(exact));
}

// Point samples and 1-sample box slices, 4 mm apart, of one seed's smooth isotropic field (48 x 48 x 4 slices
// at 1 mm), and what the profile estimate makes of each.
struct ProfileCase {
    ProfileEstimate point, thick;
    double point_misfit = 0.0, thick_misfit = 0.0;  // at the estimated widths
};
ProfileCase estimate_point_and_box_profiles(unsigned seed, std::size_t slices) {
    const std::size_t nx = 48, ny = 48, k = 4, nz = slices * k;
    const std::vector<double> fine = smooth_isotropic_field(nx, ny, nz, seed);
    const Volume point = point_samples(fine, nx, ny, slices, k);
    Volume thick(point.geometry);
    for (std::size_t c = 0; c < slices; ++c)
        for (std::size_t i = 0; i < nx * ny; ++i) {
            double acc = 0.0, weight = 0.0;
            for (int o = -int(k) / 2; o <= int(k) / 2; ++o) {
                const long z = long(c * k) + o;
                if (z < 0 || z >= long(nz)) continue;
                const double wgt = (std::abs(o) == int(k) / 2) ? 0.5 : 1.0;
                acc += wgt * fine[std::size_t(z) * nx * ny + i];
                weight += wgt;
            }
            thick.samples[c * nx * ny + i] = float(acc / weight);
        }
    fft::PlanCache plans(1);
    const double step = 1.0 / double(k);
    const PowerSpectrum point_spectrum = measure_power_spectrum(point, {0, 1}, plans);
    const PowerSpectrum thick_spectrum = measure_power_spectrum(thick, {0, 1}, plans);
    const AxisPeriodogram point_axis = measure_axis_periodogram(point, 2, plans);
    const AxisPeriodogram thick_axis = measure_axis_periodogram(thick, 2, plans);
    ProfileCase out;
    out.point = estimate_slice_width(point_axis, 4.0, step, point_spectrum);
    out.thick = estimate_slice_width(thick_axis, 4.0, step, thick_spectrum);
    out.point_misfit = spectrum_misfit(point_axis, 4.0, step, out.point.width, point_spectrum);
    out.thick_misfit = spectrum_misfit(thick_axis, 4.0, step, out.thick.width, thick_spectrum);
    return out;
}

// The bounds of the test below, which runs three of these seeds; this hidden test (fovea_unit_tests "[.sweep]")
// runs seeds 1 to 20 and prints what docs/methods.md 4.2 quotes.
void check_point_and_box_profiles(const ProfileCase& c) {
    // An isotropic field: the model describes it (auto would use the filter, not fall back).
    CHECK(c.point_misfit < 0.1 * spectrum_model_misfit_limit);
    CHECK(c.thick_misfit < 0.1 * spectrum_model_misfit_limit);
    CHECK(c.point.width <= 0.45);
    CHECK(c.thick.width >= 0.65);
    CHECK(c.thick.width <= 1.3);
    CHECK(c.thick.width - c.point.width >= 0.4);
    CHECK((c.point.plausible_low <= c.point.width && c.point.width <= c.point.plausible_high));
    CHECK((c.thick.plausible_low <= c.thick.width && c.thick.width <= c.thick.plausible_high));
}

TEST_CASE("the slice profile estimate finds point samples and box slices of a synthetic scan", "[resample][auto]") {
    // A smooth-spectrum isotropic random field at 1 mm, sampled every 4 mm along z (48 slices) as points, or as
    // 4 mm box slices (the average of the 4 thin slices around each, half weights on the two end ones). The true
    // widths are 0 and 1 sample. The estimate is a statistic of one field: the bounds hold on each of seeds 1 to
    // 20 (the sweep below), where it read 0 to 0.4 samples on the points (median 0.2) and 0.7 to 0.95 on the
    // boxes (median 0.85), biased thin on box slices (the in-plane spectrum it compares with is measured on the
    // averaged slices, smoothed too; docs/methods.md 4.2), at least 0.5 apart, with misfits 0.002 to 0.015.
    for (unsigned seed : {1u, 2u, 3u}) {
        INFO("seed " << seed);
        check_point_and_box_profiles(estimate_point_and_box_profiles(seed, 48));
    }
}

TEST_CASE("the slice profile estimate over 20 seeds (the bounds of the test above)", "[.sweep]") {
    std::vector<double> point, thick;
    std::size_t point_misses = 0, thick_misses = 0;  // plausible ranges without the true width
    for (unsigned seed = 1; seed <= 20; ++seed) {
        const ProfileCase c = estimate_point_and_box_profiles(seed, 48);
        std::printf("seed %2u: point %.2f [%.2f, %.2f] misfit %.3f; box %.2f [%.2f, %.2f] misfit %.3f\n", seed,
                    c.point.width, c.point.plausible_low, c.point.plausible_high, c.point_misfit, c.thick.width,
                    c.thick.plausible_low, c.thick.plausible_high, c.thick_misfit);
        point.push_back(c.point.width);
        thick.push_back(c.thick.width);
        point_misses += c.point.plausible_low > 0.0;
        thick_misses += c.thick.plausible_high < 1.0 || c.thick.plausible_low > 1.0;
        INFO("seed " << seed);
        check_point_and_box_profiles(c);
    }
    std::sort(point.begin(), point.end());
    std::sort(thick.begin(), thick.end());
    std::printf("point: %.2f to %.2f, median %.2f; box: %.2f to %.2f, median %.2f; ranges missing the truth: point %zu, "
                "box %zu of 20\n", point.front(), point.back(), 0.5 * (point[9] + point[10]), thick.front(), thick.back(),
                0.5 * (thick[9] + thick[10]), point_misses, thick_misses);
    // 13 point samples 8 mm apart, as Colin27's at k = 8 (the envelope test below, without its envelope).
    std::vector<double> short_axis;
    for (unsigned seed = 1; seed <= 8; ++seed) {
        const Volume v = point_samples(smooth_isotropic_field(48, 48, 104, seed), 48, 48, 13, 8);
        fft::PlanCache plans(1);
        short_axis.push_back(
            estimate_slice_width(measure_axis_periodogram(v, 2, plans), 8.0, 1.0 / 8.0, measure_power_spectrum(v, {0, 1}, plans)).width);
        std::printf("13 slices 8 mm apart, seed %u: %.2f\n", seed, short_axis.back());
    }
    std::sort(short_axis.begin(), short_axis.end());
    std::printf("13 slices: %.2f to %.2f, median %.2f\n", short_axis.front(), short_axis.back(), 0.5 * (short_axis[3] + short_axis[4]));
}

TEST_CASE("the slice profile estimate warns when a short axis cannot tell its thickness", "[resample][auto]") {
    // Point samples every 4 mm of a smooth-spectrum isotropic field over 64 and 10 slices. On 64 slices the widths
    // that fit about as well as the estimate span less than half a sample (0.15 here; 0.25 to 0.3 with six other
    // seeds). 10 slices leave 3 periodogram bins to fit, too few for the bound to mean anything: every width stays
    // plausible, and auto says so (docs/methods.md 4.2) unless the thickness is given.
    const std::size_t nx = 64, ny = 64, k = 4;
    const auto sampled = [&](std::size_t slices) {
        return point_samples(smooth_isotropic_field(nx, ny, slices * k), nx, ny, slices, k);
    };
    const std::array<std::optional<double>, 3> steps{std::nullopt, std::nullopt, 1.0 / double(k)};
    fft::PlanCache plans(1);
    const Volume long_axis = sampled(64), short_axis = sampled(10);
    const SpectrumModelChoice on_long = choose_spectrum_models(long_axis, steps, "auto", plans);
    const SpectrumModelChoice on_short = choose_spectrum_models(short_axis, steps, "auto", plans);
    // The filter is used on both (the warning is about the profile it undoes).
    REQUIRE(on_long.models[2]);
    REQUIRE(on_short.models[2]);
    const nlohmann::json& long_estimate = on_long.report.at("2").at("slice_thickness_estimate");
    const nlohmann::json& short_estimate = on_short.report.at("2").at("slice_thickness_estimate");
    INFO("64 slices: " << long_estimate.at("width_samples") << " " << long_estimate.at("plausible_samples") << " from "
                       << long_estimate.at("bins") << " bins; 10 slices: " << short_estimate.at("width_samples") << " "
                       << short_estimate.at("plausible_samples") << " from " << short_estimate.at("bins") << " bins");
    const auto span = [](const nlohmann::json& e) {
        return e.at("plausible_samples").at(1).get<double>() - e.at("plausible_samples").at(0).get<double>();
    };
    CHECK(long_estimate.at("width_samples").get<double>() <= 0.25);
    CHECK(span(long_estimate) < 0.5);
    CHECK(on_long.warnings.empty());
    CHECK(short_estimate.at("bins").get<std::size_t>() == 3);
    CHECK(span(short_estimate) == 1.5);
    REQUIRE(on_short.warnings.size() == 1);
    CHECK(on_short.warnings[0].find("axis 2: the slice thickness estimated from the spectra is uncertain: 0 to 6 mm") == 0);
    CHECK(on_short.warnings[0].find("3 spectrum bins from 10 slices") != std::string::npos);
    CHECK(choose_spectrum_models(short_axis, steps, "0", plans).warnings.empty());
}

TEST_CASE("the slice profile estimate does not take an object's extent on a short axis for a slice profile", "[resample][auto]") {
    // Point samples every 8 mm (13 slices) of the smooth isotropic field plus a smooth envelope 20 or 50 times its
    // RMS, as a head sits in its field of view. Bin 1 of a 13-slice periodogram lies in the Hann window's main lobe
    // around 0, where each beam's mean leaks in; counted as the object's spectrum it makes these point samples
    // look 0.65 samples thick with the envelope at 50 times. Without bin 1 the estimate is 0 at both amplitudes
    // on each of seeds 1 to 8. (The same 13 slices without the envelope read 0 to 0.8 samples, median 0.4, on
    // so short an axis; docs/methods.md 4.2.)
    const std::size_t nx = 48, ny = 48, nz = 104, k = 8;
    const std::vector<double> fine = smooth_isotropic_field(nx, ny, nz);
    double sum_sq = 0.0;
    for (double v : fine) sum_sq += v * v;
    const double rms = std::sqrt(sum_sq / double(fine.size()));
    for (double amplitude : {20.0, 50.0}) {
        Geometry g;
        g.size = {nx, ny, nz / k};
        g.spacing = {1.0, 1.0, double(k)};
        Volume point(g);
        for (std::size_t c = 0; c < nz / k; ++c)
            for (std::size_t y = 0; y < ny; ++y)
                for (std::size_t x = 0; x < nx; ++x) {
                    const double z = double(c * k), ex = (double(x) - 24.0) / 18.0, ey = (double(y) - 24.0) / 18.0,
                                 ez = (z - 52.0) / 40.0;
                    point.samples[(c * ny + y) * nx + x] = float(fine[((c * k) * ny + y) * nx + x] +
                                                                 amplitude * rms * std::exp(-(ex * ex + ey * ey + ez * ez)));
                }
        fft::PlanCache plans(1);
        const PowerSpectrum p = measure_power_spectrum(point, {0, 1}, plans);
        const ProfileEstimate e = estimate_slice_width(measure_axis_periodogram(point, 2, plans), double(k), 1.0 / double(k), p);
        INFO("envelope " << amplitude << " x RMS: estimated " << e.width << " samples");
        CHECK(e.width <= 0.25);
    }
}

TEST_CASE("the choice of auto is deterministic", "[resample][auto]") {
    const Volume coarse = band_limited({40, 36, 20}, {1.0, 1.0, 2.5}, {{0, 0, 0}, {3, 2, 4}, {9, 17, 9}, {21, 30, 17}});
    const ResampleGrid grid = magnify_z(coarse.geometry, 2.5);
    auto run = [&] {
        fft::PlanCache plans(1);
        const PowerSpectrum p = measure_power_spectrum(coarse, {0, 1}, plans);
        const ProfileEstimate e = estimate_slice_width(measure_axis_periodogram(coarse, 2, plans), 2.5, grid.axes[2].step, p);
        SeparableOptions o;
        o.gain[2] = spectrum_matched_gain(grid.axes[2], frequency_period(grid.axes[2].input_size, Boundary::mirror), 2.5,
                                          e.width, p, 0.1 * p.noise_floor);
        return std::make_pair(o.gain[2], resample_separable(coarse, grid, o, plans, 2).volume);
    };
    const auto [gain_a, a] = run();
    const auto [gain_b, b] = run();
    CHECK(gain_a == gain_b);
    CHECK(a.samples == b.samples);
}

TEST_CASE("the spectrum model is rejected where the in-plane spectrum does not describe the slice axis", "[resample][auto]") {
    // R5's kind of volume: a few cosines, at other frequencies through-plane than in-plane. The in-plane spectrum is
    // a few lines; predicting the slice axis' spectrum from it fails by orders of magnitude, so --method auto falls
    // back to sinc (the misfit far above the limit).
    const Index3 n{64, 64, 32};
    const Volume v = band_limited(n, {0.8, 0.8, 3.0}, {{0, 0, 0}, {40, 3, 5}, {9, 50, 11}, {57, 21, 27}});
    fft::PlanCache plans(1);
    const PowerSpectrum p = measure_power_spectrum(v, {0, 1}, plans);
    const AxisPeriodogram axis = measure_axis_periodogram(v, 2, plans);
    const ProfileEstimate e = estimate_slice_width(axis, 3.0, 0.8 / 3.0, p);
    const double misfit = spectrum_misfit(axis, 3.0, 0.8 / 3.0, e.width, p);
    const double low_band = spectrum_matched_low_band_minimum(3.0, 0.8 / 3.0, e.width, p, 0.1 * p.noise_floor);
    INFO("misfit " << misfit << ", low-band minimum " << low_band);
    CHECK((misfit > spectrum_model_misfit_limit || low_band < spectrum_matched_low_band_limit));
}

TEST_CASE("the predicted error is zero for sinc on band-limited point samples and a closed form for linear", "[resample][auto]") {
    // Coarse spacing 4 mm magnified 4x (output band |f| <= 2 cycles per input sample); P flat inside the coarse
    // Nyquist band (|f| <= 1/2) and zero outside, B = 1. sinc reconstructs exactly; linear, H = sinc^2, errs by
    // (1 - H)^2 inside the band and by its images H^2 outside it (each image band holds one alias):
    //   e = int_{|f|<1/2} (1 - sinc^2 f)^2 df + int_{1/2<|f|<2} sinc^4 f df, over a power of 1.
    const PowerSpectrum p = flat_band(0.125, 0.5);
    const double step = 0.25;
    const auto sinc_response = [](double f) { return std::abs(f) < 0.5 ? 1.0 : std::abs(f) == 0.5 ? 0.5 : 0.0; };
    CHECK(predicted_relative_mse(sinc_response, 4.0, step, 0.0, p) == Approx(0.0).margin(1e-3));
    const auto linear = [](double f) { return normalised_sinc(f) * normalised_sinc(f); };
    double expected = 0.0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {  // midpoint rule over 0 < f < 2, doubled for -f
        const double f = 2.0 * (i + 0.5) / n, h = linear(f);
        expected += 2.0 * (2.0 / n) * (f < 0.5 ? (1.0 - h) * (1.0 - h) : h * h);
    }
    // The prediction sums on P's bins (1/1024 cycle per sample here); the band edge falls on a bin, whose value
    // (an integrand of at most 1 on either side) counts in full: at most two bins' worth, 2/1024.
    CHECK(predicted_relative_mse(linear, 4.0, step, 0.0, p) == Approx(expected).margin(2.0 / 1024.0));
}

