// SPDX-License-Identifier: GPL-3.0-or-later
// Gradient estimators (docs/methods.md 4.6, issue 6): frequency responses, exactness on the functions
// each estimator reproduces, physical units, and angular error on Marschner-Lobb (R4).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "libfvr/phantoms.hpp"
#include "libresample/fft_plan_cache.hpp"
#include "libresample/gradient_estimators.hpp"

using namespace fovea;
using namespace fovea::gradient;

namespace {

constexpr double pi = std::numbers::pi;

EstimatorSpec spec_of(EstimatorKind kind, double a = -0.5, int width = 6, double alpha = 4.0) {
    return EstimatorSpec{kind, a, width, alpha};
}

// Every estimator with the parameters the issue names.
std::vector<EstimatorSpec> all_specs() {
    return {spec_of(EstimatorKind::central),
            spec_of(EstimatorKind::intermediate),
            spec_of(EstimatorKind::cubic_deriv, -0.5),
            spec_of(EstimatorKind::cubic_deriv, -1.0),
            spec_of(EstimatorKind::cubic_deriv, -1.5),
            spec_of(EstimatorKind::cubic_deriv, -2.0),
            spec_of(EstimatorKind::bspline3_deriv),
            spec_of(EstimatorKind::ideal_trunc, -0.5, 4),
            spec_of(EstimatorKind::ideal_trunc, -0.5, 6),
            spec_of(EstimatorKind::ideal_trunc, -0.5, 10),
            spec_of(EstimatorKind::goss),
            spec_of(EstimatorKind::spectral)};
}

// Composite Simpson on [a, b] with n (even) panels; error (b - a) h^4 max|f''''| / 180.
double simpson(const std::function<double(double)>& f, double a, double b, int n) {
    const double h = (b - a) / n;
    double sum = f(a) + f(b);
    for (int j = 1; j < n; ++j) sum += (j % 2 ? 4.0 : 2.0) * f(a + j * h);
    return sum * h / 3.0;
}

// |H(w)| of an odd kernel, 2 |integral_0^S k(u) sin(w u) du|, one Simpson run per half unit so the
// kinks of the effective kernels (integers and half-integers) fall on run ends.
double numeric_odd_response(const EstimatorSpec& spec, double w, double support, int panels_per_half = 400) {
    double sum = 0.0;
    for (double u = 0.0; u < support - 1e-12; u += 0.5)
        sum += simpson([&](double x) { return effective_kernel(spec, x) * std::sin(w * x); }, u, u + 0.5, panels_per_half);
    return std::abs(2.0 * sum);
}

Geometry cube(std::size_t n) {
    Geometry g;
    g.size = {n, n, n};
    return g;
}

Volume sampled(const Geometry& g, const std::function<double(const Vec3&)>& f) {
    Volume v(g);
    for (std::size_t k = 0; k < g.size[2]; ++k)
        for (std::size_t j = 0; j < g.size[1]; ++j)
            for (std::size_t i = 0; i < g.size[0]; ++i) v.at(i, j, k) = float(f({double(i), double(j), double(k)}));
    return v;
}

double angle_degrees(const Vec3& a, const Vec3& b) {
    return std::atan2(norm(cross(a, b)), dot(a, b)) * 180.0 / pi;
}

}  // namespace

TEST_CASE("estimator names parse back and bad parameters are refused", "[gradient]") {
    for (const auto& name : estimator_names()) CHECK(estimator_kind_name(parse_estimator_kind(name)) == name);
    CHECK_THROWS_AS(parse_estimator_kind("sobel"), std::invalid_argument);
    CHECK_THROWS_AS(check_spec(spec_of(EstimatorKind::ideal_trunc, -0.5, 5)), std::invalid_argument);
    CHECK_THROWS_AS(check_spec(spec_of(EstimatorKind::goss, -0.5, 6, -1.0)), std::invalid_argument);
    CHECK(estimator_label(spec_of(EstimatorKind::cubic_deriv, -2.0)) == "cubic-deriv a=-2");
}

TEST_CASE("Goss taps: cos(pi x)/x at the integers, Kaiser window, unit slope", "[gradient]") {
    // alpha = 0 is the rectangular window: (1, -1/2, 1/3) scaled by 1 / (2 (1 - 1 + 1)) = 1/2.
    const auto rect = goss_taps(0.0);
    CHECK(rect[0] == Approx(0.5).margin(1e-15));
    CHECK(rect[1] == Approx(-0.25).margin(1e-15));
    CHECK(rect[2] == Approx(1.0 / 6.0).margin(1e-15));
    for (double alpha : {0.0, 2.0, 4.0, 8.0}) {
        const auto g = goss_taps(alpha);
        CHECK(2.0 * (g[0] + 2.0 * g[1] + 3.0 * g[2]) == Approx(1.0).margin(1e-14));
    }
    // A larger alpha narrows the window: the outer tap shrinks relative to the first.
    CHECK(std::abs(goss_taps(8.0)[2] / goss_taps(8.0)[0]) < std::abs(goss_taps(4.0)[2] / goss_taps(4.0)[0]));
}

TEST_CASE("responses: central = sin w, intermediate = 2 sin(w/2) on their grids", "[gradient][response]") {
    // Both are sums of two exponentials: double rounding only (1e-14).
    for (int s = 0; s <= 64; ++s) {
        const double w = pi * s / 64.0;
        CHECK(sampled_response(spec_of(EstimatorKind::central), w, 0.0) == Approx(std::sin(w)).margin(1e-14));
        CHECK(sampled_response(spec_of(EstimatorKind::intermediate), w, 0.5) == Approx(2.0 * std::sin(w / 2.0)).margin(1e-14));
        // At the voxels the two intermediate differences average to the central difference.
        CHECK(sampled_response(spec_of(EstimatorKind::intermediate), w, 0.0) == Approx(std::sin(w)).margin(1e-14));
        // Off the grid: the central difference at the two neighbouring voxels, mixed (1 - t, t), so
        // |H_t| = |sin w| |(1 - t) + t exp(-i w)| = |sin w| sqrt((1-t)^2 + t^2 + 2 t (1-t) cos w).
        for (double t : {0.2, 0.4, 0.5}) {
            const double mix = std::sqrt((1 - t) * (1 - t) + t * t + 2 * t * (1 - t) * std::cos(w));
            CHECK(sampled_response(spec_of(EstimatorKind::central), w, t) == Approx(std::abs(std::sin(w)) * mix).margin(1e-14));
        }
        // Continuous: the grid filter times the linear interpolation's sinc^2(w/2).
        const double s2 = w == 0.0 ? 1.0 : std::pow(std::sin(w / 2.0) / (w / 2.0), 2);
        CHECK(continuous_response(spec_of(EstimatorKind::central), w) == Approx(std::sin(w) * s2).margin(1e-14));
    }
}

TEST_CASE("responses: the cubic's transform at pi is 48/pi^4 for any a (numerically)", "[gradient][response]") {
    // H(w) = i w R(w), so |H(pi)| = pi 48/pi^4. The integral of r'(x) sin(pi x) is by Simpson with
    // h = 1/800 per half unit: the integrand is a quadratic times sin on each half unit, so
    // |f''''| <= pi^4 3 + 4 pi^3 12 + 6 pi^2 12 < 2900 (|r'| <= 3, |r''| <= 12, |r'''| <= 12 for
    // |a| <= 2), error <= 2 h^4 2900 / 180 < 1e-10.
    for (double a : {-0.5, -0.75, -1.0, -1.5, -2.0, 0.25}) {
        const EstimatorSpec cubic = spec_of(EstimatorKind::cubic_deriv, a);
        const double numeric = numeric_odd_response(cubic, pi, 2.0);
        CHECK(numeric / pi == Approx(48.0 / std::pow(pi, 4)).margin(1e-10));
        CHECK(continuous_response(cubic, pi) == Approx(48.0 / std::pow(pi, 3)).margin(1e-12));
    }
}

TEST_CASE("responses: closed forms agree with the transform of the effective kernel", "[gradient][response]") {
    // Simpson on half units of piecewise smooth kernels (polynomial x sin pieces; bspline3's
    // cardinal kernel is a sum of such pieces truncated at 1e-17): error well below 1e-8.
    const std::vector<EstimatorSpec> specs{spec_of(EstimatorKind::central), spec_of(EstimatorKind::intermediate),
                                           spec_of(EstimatorKind::goss), spec_of(EstimatorKind::cubic_deriv, -1.5),
                                           spec_of(EstimatorKind::bspline3_deriv), spec_of(EstimatorKind::ideal_trunc, -0.5, 4),
                                           spec_of(EstimatorKind::ideal_trunc, -0.5, 10)};
    for (const auto& spec : specs)
        for (double w : {0.3, 1.0, 2.0, 3.0, 4.5}) {
            INFO(estimator_label(spec) << " at w = " << w);
            const double support = spec.kind == EstimatorKind::bspline3_deriv ? 14.0 : effective_support(spec);
            CHECK(numeric_odd_response(spec, w, support, 200) == Approx(continuous_response(spec, w)).margin(1e-8));
        }
}

// The truncated ideal derivative's taps from its definition, independently of the library: the
// derivative of sinc at the integers, (-1)^(p+1)/p, for p = 1..L, the tap at p = L at half weight.
std::vector<double> sawtooth_taps(int width) {
    const int L = width / 2;
    std::vector<double> h;
    for (int p = 1; p <= L; ++p) h.push_back((p % 2 ? 1.0 : -1.0) / p * (p == L ? 0.5 : 1.0));
    return h;
}
// The on-grid response 2 sum_p h_p sin(p w) of an odd filter with taps h_1..h_P.
double odd_response(const std::vector<double>& h, double w) {
    double r = 0.0;
    for (std::size_t p = 1; p <= h.size(); ++p) r += 2.0 * h[p - 1] * std::sin(double(p) * w);
    return r;
}

TEST_CASE("responses: ideal-trunc on the grid is the sawtooth's Fourier series cut at width/2 terms", "[gradient][response]") {
    // w = 2 sum_{p>=1} (-1)^(p+1) sin(p w)/p on (-pi, pi). With the last kept term halved,
    // w - H_L(w) = 2 sum_{p>L} (-1)^(p+1) sin(p w)/p + (-1)^(L+1) sin(L w)/L. Abel summation with
    // |sum_{q=L+1}^{P} (-1)^(q+1) sin(q w)| = |Im sum e^{iq(w+pi)}| <= 1/cos(w/2) bounds the first
    // part by 2/((L+1) cos(w/2)): |w - H_L| <= 2/((L+1) cos(w/2)) + 1/L. Over the whole period,
    // Parseval gives the mean square exactly: (1/2pi) int |w - H_L|^2 = 2 sum_{p>L} 1/p^2 + 1/(2 L^2).
    double previous_mean_square = 1e9;
    for (int width : {4, 6, 10}) {
        const EstimatorSpec spec = spec_of(EstimatorKind::ideal_trunc, -0.5, width);
        const std::vector<double> h = sawtooth_taps(width);
        REQUIRE(ideal_trunc_taps(width) == h);
        const int L = width / 2;
        for (int s = 1; s <= 40; ++s) {
            const double w = 0.95 * pi * s / 40.0;
            INFO("width " << width << ", w = " << w);
            CHECK(sampled_response(spec, w, 0.0) == Approx(std::abs(odd_response(h, w))).margin(1e-13));
            CHECK(std::abs(odd_response(h, w) - w) <= 2.0 / ((L + 1) * std::cos(w / 2.0)) + 1.0 / L);
        }
        // Midpoint rule on the periodic error, which jumps by 2 pi at +-pi: O(h) = 2 pi / 20000.
        double sum2 = 0.0;
        const int steps = 20000;
        for (int s = 0; s < steps; ++s) {
            const double w = -pi + (s + 0.5) * 2.0 * pi / steps;
            sum2 += std::pow(w - odd_response(h, w), 2);
        }
        const double mean_square = sum2 / steps;
        double tail = pi * pi / 6.0;
        for (int p = 1; p <= L; ++p) tail -= 1.0 / (double(p) * p);
        INFO("width " << width);
        CHECK(mean_square == Approx(2.0 * tail + 0.5 / (double(L) * L)).margin(2e-3));
        CHECK(mean_square < previous_mean_square);
        previous_mean_square = mean_square;
        // Off the grid: the filter at the two neighbouring voxels mixed (1 - t, t), as for central.
        for (double t : {0.2, 0.5})
            for (double w : {0.5, 2.0}) {
                const double mix = std::sqrt((1 - t) * (1 - t) + t * t + 2 * t * (1 - t) * std::cos(w));
                CHECK(sampled_response(spec, w, t) == Approx(std::abs(odd_response(h, w)) * mix).margin(1e-13));
            }
    }
    // Where it fails: on smooth signals. H(w) = w - m3 w^3/6 + O(w^5) with m3 = 2 sum p^3 h_p:
    // central 1, ideal-trunc -2, 3, 5 for widths 4, 6, 10 (1 - 2; 1 - 4 + 9/2; 1 - 4 + 9 - 16 + 25/2).
    // Its low-frequency error is 2 to 5 times that of central differences and grows with the width.
    const std::vector<double> m3{-2.0, 3.0, 5.0};
    int i = 0;
    for (int width : {4, 6, 10}) {
        const std::vector<double> h = sawtooth_taps(width);
        double moment = 0.0;
        for (std::size_t p = 1; p <= h.size(); ++p) moment += 2.0 * std::pow(double(p), 3) * h[p - 1];
        CHECK(moment == Approx(m3[std::size_t(i++)]).margin(1e-14));
        const double w = 0.2;
        const EstimatorSpec spec = spec_of(EstimatorKind::ideal_trunc, -0.5, width);
        CHECK(std::abs(sampled_response(spec, w, 0.0) - w) > 1.9 * std::abs(std::sin(w) - w));
    }
}

// Keys' cubic reproduces ramps only for a = -1/2 (Keys 1981: other a are first-order accurate), so
// its derivative is exact on linear functions only there; spectral assumes periodic data.
bool reproduces_ramps(const EstimatorSpec& spec) {
    return spec.kind != EstimatorKind::spectral && !(spec.kind == EstimatorKind::cubic_deriv && spec.a != -0.5);
}

TEST_CASE("estimators are exact on linear functions (cubic-deriv only for a = -0.5)", "[gradient][exact]") {
    // Samples 3 + 0.75 i - 1.25 j + 0.5 k are exact in float, so only double rounding of the
    // weighted sums remains (1e-10 is far above it). Points stay 6 voxels from the faces, beyond
    // every support: the mirror boundary is not linear. bspline3 stores float coefficients after
    // three prefilter passes (|c| <= 40, 3 x ulp/2 = 7e-6, weights with sum |d| <= 1) and feels the
    // mirror through the prefilter's decay |z|^d, |z| = 0.268, d >= 12: 80 x 0.268^12 < 1e-5.
    const Geometry g = cube(28);
    const Volume v = sampled(g, [](const Vec3& x) { return 3.0 + 0.75 * x[0] - 1.25 * x[1] + 0.5 * x[2]; });
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> inside(12.0, 15.0);
    for (const auto& spec : all_specs()) {
        if (!reproduces_ramps(spec)) continue;
        const GradientField field(v, spec);
        const double tolerance = spec.kind == EstimatorKind::bspline3_deriv ? 5e-5 : 1e-10;
        for (int p = 0; p < 50; ++p) {
            const Vec3 x{inside(rng), inside(rng), inside(rng)};
            const ValueGradient vg = field.at_index(x);
            INFO(estimator_label(spec) << " at " << x[0] << "," << x[1] << "," << x[2]);
            CHECK(vg.gradient[0] == Approx(0.75).margin(tolerance));
            CHECK(vg.gradient[1] == Approx(-1.25).margin(tolerance));
            CHECK(vg.gradient[2] == Approx(0.5).margin(tolerance));
        }
    }
    // The cubic's weights are r0 + a r1, so its ramp error is linear in a and vanishes at -1/2:
    // error(a) = (a + 1/2) E(t). The ratio at one point is (a + 1/2) / (a' + 1/2) to rounding.
    const Vec3 x{13.3, 13.0, 13.0};
    auto ramp_error = [&](double a) { return GradientField(v, spec_of(EstimatorKind::cubic_deriv, a)).at_index(x).gradient[0] - 0.75; };
    const double e1 = ramp_error(-1.0), e2 = ramp_error(-2.0);
    CHECK(std::abs(e1) > 1e-3);
    CHECK(e2 / e1 == Approx(3.0).margin(1e-9));
}

TEST_CASE("cubic-deriv a=-0.5 is exact on quadratics, bspline3-deriv on cubics", "[gradient][exact]") {
    std::mt19937_64 rng(5);
    SECTION("Keys a = -0.5 reproduces polynomials of degree 2 per axis") {
        // Samples in steps of 1/8 below 2^21: exact in float; double rounding only.
        const Geometry g = cube(24);
        auto f = [](const Vec3& x) { return 0.5 * x[0] * x[0] - 0.25 * x[1] * x[2] + 0.125 * x[2] * x[2] + x[0]; };
        const Volume v = sampled(g, f);
        const GradientField field(v, spec_of(EstimatorKind::cubic_deriv, -0.5));
        std::uniform_real_distribution<double> inside(3.0, 20.0);
        for (int p = 0; p < 100; ++p) {
            const Vec3 x{inside(rng), inside(rng), inside(rng)};
            const ValueGradient vg = field.at_index(x);
            CHECK(vg.value == Approx(f(x)).margin(1e-9));
            CHECK(vg.gradient[0] == Approx(x[0] + 1.0).margin(1e-9));
            CHECK(vg.gradient[1] == Approx(-0.25 * x[2]).margin(1e-9));
            CHECK(vg.gradient[2] == Approx(-0.25 * x[1] + 0.25 * x[2]).margin(1e-9));
        }
        // Other a only reproduce ramps: a = -1 misses the curvature of x^2 by a visible amount.
        const GradientField other(v, spec_of(EstimatorKind::cubic_deriv, -1.0));
        CHECK(std::abs(other.at_index({10.3, 10.0, 10.0}).gradient[0] - 11.3) > 1e-3);
    }
    SECTION("cubic B-spline reproduces cubics") {
        // f = (i - 16)^3 / 64 along x (|f| <= 64): float coefficients after 3 passes carry 3 x 64 x
        // 6e-8 = 1.2e-5, and the mirror ends reach the middle through |z|^12 x 2 x 64 / (1 - |z|)
        // = 2.5e-5; the derivative weights have sum |d| <= 1: tolerance 1e-4 (|f'| up to 12).
        const Geometry g = cube(32);
        const Volume v = sampled(g, [](const Vec3& x) { return std::pow(x[0] - 16.0, 3) / 64.0 + 0.5 * x[1]; });
        const GradientField field(v, spec_of(EstimatorKind::bspline3_deriv));
        std::uniform_real_distribution<double> inside(12.0, 20.0);
        for (int p = 0; p < 100; ++p) {
            const Vec3 x{inside(rng), inside(rng), inside(rng)};
            const ValueGradient vg = field.at_index(x);
            CHECK(vg.gradient[0] == Approx(3.0 * std::pow(x[0] - 16.0, 2) / 64.0).margin(1e-4));
            CHECK(vg.gradient[1] == Approx(0.5).margin(1e-4));
            CHECK(vg.gradient[2] == Approx(0.0).margin(1e-4));
        }
    }
}

// The estimators that filter on the grid with an odd filter, then interpolate trilinearly.
std::vector<EstimatorSpec> odd_grid_specs() {
    return {spec_of(EstimatorKind::central), spec_of(EstimatorKind::goss), spec_of(EstimatorKind::goss, -0.5, 6, 0.0),
            spec_of(EstimatorKind::ideal_trunc, -0.5, 4), spec_of(EstimatorKind::ideal_trunc, -0.5, 6),
            spec_of(EstimatorKind::ideal_trunc, -0.5, 10)};
}
// Their taps h_1..h_P from the definitions (goss_taps is checked against its formula above).
std::vector<double> definition_taps(const EstimatorSpec& spec) {
    if (spec.kind == EstimatorKind::central) return {0.5};
    if (spec.kind == EstimatorKind::goss) {
        const auto g = goss_taps(spec.alpha);
        return {g.begin(), g.end()};
    }
    return sawtooth_taps(spec.width);
}

TEST_CASE("grid filters are exact on quadratics and miss cubics by their third moment", "[gradient][exact]") {
    // An odd filter with 2 sum p h_p = 1 gives, at voxel i, sum h_p ((i+p)^2 - (i-p)^2) = 2i exactly
    // and sum h_p ((i+p)^3 - (i-p)^3) = 3 i^2 + m3, m3 = 2 sum p^3 h_p. Trilinear interpolation
    // reproduces the (bi)linear gradients of quadratics; along x it takes 3 x^2 to 3 (x^2 + t (1 - t)),
    // t = frac(x). So for f = c (x - x0)^3 the x-derivative misses by exactly c (3 t (1 - t) + m3).
    // Samples on multiples of 1/64 below 2^17 are exact in float: double rounding only (1e-9).
    std::mt19937_64 rng(21);
    const Geometry g = cube(32);
    auto quadratic = [](const Vec3& x) { return 0.5 * x[0] * x[0] - 0.25 * x[1] * x[2] + 0.125 * x[2] * x[2] + x[0]; };
    const Volume vq = sampled(g, quadratic);
    const Volume vc = sampled(g, [](const Vec3& x) { return std::pow(x[0] - 16.0, 3) / 64.0 + 0.5 * x[1]; });
    std::uniform_real_distribution<double> inside(7.0, 24.0);
    for (const auto& spec : odd_grid_specs()) {
        const std::vector<double> h = definition_taps(spec);
        double m3 = 0.0;
        for (std::size_t p = 1; p <= h.size(); ++p) m3 += 2.0 * std::pow(double(p), 3) * h[p - 1];
        const GradientField fq(vq, spec), fc(vc, spec);
        for (int n = 0; n < 50; ++n) {
            const Vec3 x{inside(rng), inside(rng), inside(rng)};
            INFO(estimator_label(spec) << " at " << x[0] << "," << x[1] << "," << x[2]);
            const Vec3 gq = fq.at_index(x).gradient;
            CHECK(gq[0] == Approx(x[0] + 1.0).margin(1e-9));
            CHECK(gq[1] == Approx(-0.25 * x[2]).margin(1e-9));
            CHECK(gq[2] == Approx(-0.25 * x[1] + 0.25 * x[2]).margin(1e-9));
            const double t = x[0] - std::floor(x[0]);
            const Vec3 gc = fc.at_index(x).gradient;
            CHECK(gc[0] - 3.0 * std::pow(x[0] - 16.0, 2) / 64.0 == Approx((3.0 * t * (1.0 - t) + m3) / 64.0).margin(1e-9));
            CHECK(gc[1] == Approx(0.5).margin(1e-9));
        }
    }
}

TEST_CASE("grid-filtered gradients of band-limited cosines: closed form at the voxels, derived bound between", "[gradient][exact]") {
    // f = cos(wx i) cos(wy j) cos(wz k) with w = pi m / (n - 1) is its own whole-sample mirror
    // extension, so every estimator sees it unbounded. At voxel i an odd filter returns
    // -H(wx) sin(wx i) cos(wy j) cos(wz k), H(w) = 2 sum h_p sin(p w) (spectral: H = w exactly, the
    // mirror period being 2n - 2); between voxels, the trilinear interpolation of those values.
    // Tolerance: float samples (ulp/2 = 6e-8) times sum 2|h_p| <= 4.4, plus the float FFT round trip
    // for spectral (2e-5, the test above): 3e-5.
    // The error against the analytic gradient: D_x - f_x = (H/wx) (I[f_x] - f_x) + (H/wx - 1) f_x,
    // and tensor-product linear interpolation misses by at most sum_a max|d_a^2 f_x| / 8 =
    // wx |w|^2 / 8, so |D_x - f_x| <= |H(wx)| |w|^2 / 8 + |wx - H(wx)|.
    Geometry g;
    g.size = {25, 21, 17};
    const double wx = 3.0 * pi / 24.0, wy = 2.0 * pi / 20.0, wz = pi / 16.0, w2 = wx * wx + wy * wy + wz * wz;
    auto f = [&](const Vec3& x) { return std::cos(wx * x[0]) * std::cos(wy * x[1]) * std::cos(wz * x[2]); };
    const Volume v = sampled(g, f);
    fft::PlanCache plans(1, fft::Rigor::estimate);
    std::vector<EstimatorSpec> specs = odd_grid_specs();
    specs.push_back(spec_of(EstimatorKind::spectral));
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> anywhere(0.0, 16.0);
    for (const auto& spec : specs) {
        const GradientField field(v, spec, &plans, 2);
        const std::array<double, 3> w{wx, wy, wz};
        std::array<double, 3> H{};
        for (int a = 0; a < 3; ++a) H[a] = spec.kind == EstimatorKind::spectral ? w[a] : odd_response(definition_taps(spec), w[a]);
        // The filter's value at a voxel, axis a.
        auto at_voxel = [&](int a, const std::array<double, 3>& i) {
            double r = -H[a];
            for (int b = 0; b < 3; ++b) r *= b == a ? std::sin(w[b] * i[b]) : std::cos(w[b] * i[b]);
            return r;
        };
        double worst_bound_ratio = 0.0;
        for (int n = 0; n < 200; ++n) {
            const Vec3 x{anywhere(rng), anywhere(rng), anywhere(rng)};
            const Vec3 got = field.at_index(x).gradient;
            std::array<double, 3> base, t;
            for (int a = 0; a < 3; ++a) base[a] = std::floor(x[a]), t[a] = x[a] - base[a];
            for (int a = 0; a < 3; ++a) {
                double expected = 0.0;
                for (int corner = 0; corner < 8; ++corner) {
                    std::array<double, 3> i;
                    double weight = 1.0;
                    for (int b = 0; b < 3; ++b) {
                        const int bit = (corner >> b) & 1;
                        i[b] = base[b] + bit;
                        weight *= bit ? t[b] : 1.0 - t[b];
                    }
                    expected += weight * at_voxel(a, i);
                }
                Vec3 truth{1.0, 1.0, 1.0};
                for (int b = 0; b < 3; ++b) truth[a] *= b == a ? -w[b] * std::sin(w[b] * x[b]) : std::cos(w[b] * x[b]);
                const double bound = std::abs(H[a]) * w2 / 8.0 + std::abs(w[a] - H[a]);
                INFO(estimator_label(spec) << " axis " << a << " at " << x[0] << "," << x[1] << "," << x[2]);
                CHECK(got[a] == Approx(expected).margin(3e-5));
                CHECK(std::abs(got[a] - truth[a]) <= bound + 3e-5);
                worst_bound_ratio = std::max(worst_bound_ratio, std::abs(got[a] - truth[a]) / bound);
            }
        }
        std::printf("cosines: %-18s H(wx)/wx %.5f, worst error / bound %.3f\n", estimator_label(spec).c_str(), H[0] / wx,
                    worst_bound_ratio);
    }
}

TEST_CASE("spectral is exact on periodic band-limited cosines at the voxels", "[gradient][exact]") {
    // Float samples (ulp/2 = 6e-8 of |f| <= 1) through a float FFT round trip of N = 1920 samples
    // (error ~ eps (1 + 2 log2 N) = 1.4e-6 of sum |a_k| <= 1), times |omega| <= pi per voxel:
    // below 5e-6 per voxel; tolerance 2e-5.
    Geometry g;
    g.size = {16, 12, 10};
    const auto sum = phantom::make_cosine_sum(g.size, 4, 21, 0.4, true);
    const Volume v = phantom::sample_cosines(g, sum, 1);
    const phantom::PhantomPlacement place = phantom::placement_filling(g);
    fft::PlanCache plans(1, fft::Rigor::estimate);
    EstimatorSpec periodic = spec_of(EstimatorKind::spectral);
    periodic.boundary = SpectralBoundary::periodic;
    const GradientField field(v, periodic, &plans, 1);
    double worst = 0.0;
    for (std::size_t k = 0; k < g.size[2]; ++k)
        for (std::size_t j = 0; j < g.size[1]; ++j)
            for (std::size_t i = 0; i < g.size[0]; ++i) {
                const Vec3 index{double(i), double(j), double(k)};
                const Vec3 p = g.index_to_physical(index);
                const Vec3 truth = phantom::gradient_to_physical(place, sum.gradient(phantom::to_phantom_units(place, p)));
                const ValueGradient vg = field.at_physical(p);
                worst = std::max(worst, norm(vg.gradient - truth));
            }
    CHECK(worst < 2e-5);
    // Central differences on the same data miss by far more (sin w vs w at up to 0.4 cycles/voxel).
    const GradientField central(v, spec_of(EstimatorKind::central));
    const Vec3 p = g.index_to_physical({5, 5, 5});
    const Vec3 truth = phantom::gradient_to_physical(place, sum.gradient(phantom::to_phantom_units(place, p)));
    CHECK(norm(central.at_physical(p).gradient - truth) > 100.0 * 2e-5);
}

TEST_CASE("spectral with the mirror boundary is exact on mirror-symmetric cosines", "[gradient][exact]") {
    // cos(pi m i / (n - 1)) is the period-(2n - 2) cosine cos(2 pi m i / (2n - 2)), the whole-sample
    // mirror extension of itself: exact up to float rounding as in the periodic case (tolerance
    // 2e-5 per voxel). The periodic boundary on the same data jumps at the ends and rings.
    Geometry g;
    g.size = {17, 12, 9};
    const double px = pi / 16.0, py = pi / 11.0, pz = pi / 8.0;
    const Volume v = sampled(g, [&](const Vec3& x) {
        return std::cos(2.0 * px * x[0]) + 0.5 * std::cos(3.0 * py * x[1]) * std::cos(pz * x[2]);
    });
    fft::PlanCache plans(1, fft::Rigor::estimate);
    const GradientField mirror(v, spec_of(EstimatorKind::spectral), &plans, 2);
    EstimatorSpec periodic_spec = spec_of(EstimatorKind::spectral);
    periodic_spec.boundary = SpectralBoundary::periodic;
    const GradientField periodic(v, periodic_spec, &plans, 2);
    double worst = 0.0, worst_periodic = 0.0;
    for (std::size_t k = 0; k < g.size[2]; ++k)
        for (std::size_t j = 0; j < g.size[1]; ++j)
            for (std::size_t i = 0; i < g.size[0]; ++i) {
                const Vec3 x{double(i), double(j), double(k)};
                const Vec3 truth{-2.0 * px * std::sin(2.0 * px * x[0]),
                                 -1.5 * py * std::sin(3.0 * py * x[1]) * std::cos(pz * x[2]),
                                 -0.5 * pz * std::cos(3.0 * py * x[1]) * std::sin(pz * x[2])};
                worst = std::max(worst, norm(mirror.at_index(x).gradient - truth));
                worst_periodic = std::max(worst_periodic, norm(periodic.at_index(x).gradient - truth));
            }
    CHECK(worst < 2e-5);
    CHECK(worst_periodic > 0.01);
}

TEST_CASE("gradients are per mm with anisotropic spacing and an oblique direction", "[gradient][physical]") {
    // f(p) = 2 + g . p in physical space, sampled on a rotated anisotropic grid. Float samples of
    // |f| <= 40 carry 2.4e-6; per voxel the filters sum |d| |w| |w| <= 4 x 1.5^2 (cubic a = -2),
    // over the smallest spacing 0.8: <= 7e-5 per mm. bspline3 adds the mirror term 0.268^9 x 60
    // (jump of the mirrored ramp) < 4e-4. Points stay 9 voxels inside.
    Geometry g;
    g.size = {26, 24, 22};
    g.spacing = {0.8, 1.3, 2.1};
    g.origin = {-10.0, 5.0, 20.0};
    const double c = std::cos(0.5), s = std::sin(0.5), c2 = std::cos(0.3), s2 = std::sin(0.3);
    // Rotation about z by 0.5 rad, then about x by 0.3 rad.
    const Mat3 rz{{{c, -s, 0.0}, {s, c, 0.0}, {0.0, 0.0, 1.0}}};
    const Mat3 rx{{{1.0, 0.0, 0.0}, {0.0, c2, -s2}, {0.0, s2, c2}}};
    g.direction = multiply(rx, rz);
    const Vec3 slope{0.3, -0.2, 0.5};
    Volume v(g);
    for (std::size_t k = 0; k < g.size[2]; ++k)
        for (std::size_t j = 0; j < g.size[1]; ++j)
            for (std::size_t i = 0; i < g.size[0]; ++i)
                v.at(i, j, k) = float(2.0 + dot(slope, g.index_to_physical({double(i), double(j), double(k)})));
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> t(0.0, 1.0);
    for (const auto& spec : all_specs()) {
        if (!reproduces_ramps(spec)) continue;
        const GradientField field(v, spec);
        const double tolerance = spec.kind == EstimatorKind::bspline3_deriv ? 4e-4 : 7e-5;
        for (int p = 0; p < 20; ++p) {
            Vec3 index;
            for (int a = 0; a < 3; ++a) index[a] = 9.0 + t(rng) * (double(g.size[a]) - 19.0);
            const Vec3 point = g.index_to_physical(index);
            const ValueGradient vg = field.at_physical(point);
            INFO(estimator_label(spec));
            CHECK(norm(vg.gradient - slope) < tolerance);
        }
    }
}

TEST_CASE("gradient_on_grid matches point evaluation, on the input grid and another", "[gradient]") {
    const Geometry g = cube(10);
    const Volume v = sampled(g, [](const Vec3& x) { return std::sin(0.4 * x[0]) * std::cos(0.3 * x[1]) + 0.1 * x[2]; });
    const GradientField field(v, spec_of(EstimatorKind::cubic_deriv, -0.5));
    Geometry other = g;
    other.size = {7, 5, 4};
    other.spacing = {1.3, 1.7, 2.0};
    other.origin = {0.5, 0.25, 1.0};
    for (const Geometry& grid : {g, other}) {
        const GridGradient out = gradient_on_grid(field, grid, {true, true}, 2);
        REQUIRE(out.vectors.size() == 3 * grid.voxel_count());
        REQUIRE(out.magnitude.samples.size() == grid.voxel_count());
        const Vec3 index{3.0, 2.0, 1.0};
        const std::size_t at = 3 + grid.size[0] * (2 + grid.size[1] * 1);
        const Vec3 truth = field.at_physical(grid.index_to_physical(index)).gradient;
        for (int a = 0; a < 3; ++a) CHECK(out.vectors[3 * at + a] == Approx(truth[a]).margin(1e-6));
        CHECK(out.magnitude.samples[at] == Approx(norm(truth)).margin(1e-6));
    }
}

TEST_CASE("Marschner-Lobb angular error at 1000 off-grid points (R4)", "[gradient][marschner-lobb]") {
    // Mean and 95th percentile of the angle between estimated and analytic gradients. The claims
    // under test (docs/methods.md 4.6): the derivative of the Catmull-Rom cubic and of the
    // prefiltered cubic B-spline, Goss's filter and the truncated ideal derivative (on the grid,
    // then trilinear) beat central differences with trilinear interpolation in mean angle, at both
    // sizes. These are measured orderings; the bounds derived from the maths are in the cosine and
    // polynomial tests above. The B-spline also beats it at the 95th percentile;
    // Catmull-Rom does not (its response varies with the offset, see sampled_response), so that
    // is printed, not asserted.
    const phantom::MarschnerLobb ml;
    for (std::size_t n : {std::size_t(40), std::size_t(64)}) {
        const Geometry g = cube(n);
        const Volume v = phantom::sample_marschner_lobb(g, ml, 2);
        const phantom::PhantomPlacement place = phantom::placement_filling(g);
        std::mt19937_64 rng(1996);
        // Off-grid points at least 6 voxels inside, where no estimator's support reaches the mirror.
        std::uniform_real_distribution<double> inside(6.0, double(n) - 7.0);
        std::vector<Vec3> points(1000);
        for (Vec3& p : points) p = {inside(rng), inside(rng), inside(rng)};
        fft::PlanCache plans(1, fft::Rigor::estimate);
        std::map<std::string, std::pair<double, double>> stats;
        std::printf("Marschner-Lobb %zu^3, 1000 points: estimator, mean angle, p95 angle (degrees)\n", n);
        for (const auto& spec : all_specs()) {
            const GradientField field(v, spec, &plans, 2);
            std::vector<double> angles;
            for (const Vec3& x : points) {
                const Vec3 p = g.index_to_physical(x);
                const Vec3 truth = phantom::gradient_to_physical(place, ml.gradient(phantom::to_phantom_units(place, p)));
                angles.push_back(angle_degrees(field.at_physical(p).gradient, truth));
            }
            double mean = 0.0;
            for (double a : angles) mean += a;
            mean /= double(angles.size());
            std::sort(angles.begin(), angles.end());
            const double p95 = angles[std::size_t(0.95 * double(angles.size()))];
            stats[estimator_label(spec)] = {mean, p95};
            std::printf("  %-22s %7.3f %7.3f\n", estimator_label(spec).c_str(), mean, p95);
        }
        const auto central = stats.at("central");
        for (const char* better : {"cubic-deriv a=-0.5", "bspline3-deriv", "goss alpha=4", "ideal-trunc w=4",
                                   "ideal-trunc w=6", "ideal-trunc w=10"}) {
            INFO(n << "^3: " << better << " vs central");
            CHECK(stats.at(better).first < central.first);
        }
        CHECK(stats.at("bspline3-deriv").second < central.second);
        // Spectral (mirror) assumes data without content near Nyquist at the faces: it beats central
        // at 64^3 (4.8 against 8.2 degrees) but only just at the classic 40^3 (21.0 against 22.0).
        if (n == 64) CHECK(stats.at("spectral").first < central.first);
    }
}
