// SPDX-License-Identifier: GPL-3.0-or-later
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include "libresample/kernels.hpp"

using namespace fovea;

namespace {

constexpr double pi = std::numbers::pi;
constexpr double eps = std::numeric_limits<double>::epsilon();

const std::vector<double> cubic_params{-0.5, -0.75, -1.0, -1.5, -2.0};

Kernel cubic(double a) { return Kernel{KernelKind::cubic, a, 3}; }
Kernel lanczos(int r) { return Kernel{KernelKind::lanczos, -0.5, r}; }
Kernel of_kind(KernelKind kind) { return Kernel{kind, -0.5, 3}; }

// Every kernel family, with the cubic over its parameter range and Lanczos over a few radii.
std::vector<Kernel> all_kernels() {
    std::vector<Kernel> ks{of_kind(KernelKind::nearest), of_kind(KernelKind::linear),
                           of_kind(KernelKind::bspline3)};
    for (double a : cubic_params) ks.push_back(cubic(a));
    for (int r : {1, 2, 3, 5}) ks.push_back(lanczos(r));
    return ks;
}

// sum_i k(x - i) f(i) over every i the support reaches.
double reconstruct(const Kernel& k, double x, const std::function<double(double)>& f) {
    double sum = 0.0;
    for (int i = -20; i <= 20; ++i) sum += k.value(x - i) * f(i);
    return sum;
}

// Composite Simpson on [a, b] with n (even) panels; error (b - a) h^4 max|f''''| / 180.
double simpson(const std::function<double(double)>& f, double a, double b, int n) {
    const double h = (b - a) / n;
    double sum = f(a) + f(b);
    for (int j = 1; j < n; ++j) sum += (j % 2 ? 4.0 : 2.0) * f(a + j * h);
    return sum * h / 3.0;
}

// Brute-force transform 2 * integral_0^support k(x) cos(w x) dx, one Simpson run per unit interval so
// that the kernels' knots (integers) fall on panel ends and the integrand is smooth inside each run.
double numeric_spectrum(const Kernel& k, double w, int panels_per_unit = 4000) {
    double sum = 0.0;
    const int units = static_cast<int>(std::ceil(k.support()));
    for (int u = 0; u < units; ++u)
        sum += simpson([&](double x) { return k.value(x) * std::cos(w * x); }, u, u + 1, panels_per_unit);
    return 2.0 * sum;
}

std::vector<float> random_samples(std::size_t count, unsigned seed) {
    std::mt19937 engine(seed);
    std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
    std::vector<float> v(count);
    for (float& x : v) x = uniform(engine);
    return v;
}

// x_j = c_{j-1}/6 + 2 c_j/3 + c_{j+1}/6 with mirrored coefficients (c_{-1} = c_1, c_n = c_{n-2}).
double bspline_at_knot(const std::vector<double>& c, std::size_t j) {
    const std::size_t n = c.size();
    if (n == 1) return c[0];
    const double left = j == 0 ? c[1] : c[j - 1];
    const double right = j + 1 == n ? c[n - 2] : c[j + 1];
    return left / 6.0 + 2.0 * c[j] / 3.0 + right / 6.0;
}

}  // namespace

TEST_CASE("interpolating kernels are 1 at 0 and 0 at the other integers, beta3 is 2/3 and 1/6", "[kernel]") {
    // Exact arithmetic gives these values; the cubic pieces are exact in double at integers, and
    // sin(pi i) for Lanczos is off by about i * pi * eps, so 1e-15 absolute covers every case.
    std::vector<Kernel> interpolating{of_kind(KernelKind::linear)};
    for (double a : cubic_params) interpolating.push_back(cubic(a));
    for (int r : {1, 2, 3, 8}) interpolating.push_back(lanczos(r));
    for (const Kernel& k : interpolating) {
        INFO(k.spec());
        CHECK(k.value(0.0) == 1.0);
        for (int i = 1; i <= 10; ++i) {
            CHECK(std::abs(k.value(i)) < 1e-15);
            CHECK(std::abs(k.value(-i)) < 1e-15);
        }
    }
    const Kernel b = of_kind(KernelKind::bspline3);
    CHECK(b.value(0.0) == Approx(2.0 / 3.0).epsilon(1e-15));
    CHECK(b.value(1.0) == Approx(1.0 / 6.0).epsilon(1e-15));
    CHECK(b.value(-1.0) == Approx(1.0 / 6.0).epsilon(1e-15));
    CHECK(b.value(2.0) == 0.0);
    CHECK(b.needs_prefilter());
    CHECK_FALSE(cubic(-0.5).needs_prefilter());
}

TEST_CASE("support is the half-width of the nonzero part", "[kernel]") {
    for (const Kernel& k : all_kernels()) {
        INFO(k.spec());
        const double s = k.support();
        CHECK(s == (k.kind == KernelKind::nearest   ? 0.5
                    : k.kind == KernelKind::linear  ? 1.0
                    : k.kind == KernelKind::lanczos ? double(k.radius)
                                                    : 2.0));
        CHECK(k.value(s + 1e-9) == 0.0);
        CHECK(k.value(-s - 1e-9) == 0.0);
        CHECK(k.value(s - 0.25) != 0.0);
    }
}

TEST_CASE("nearest is half-open so a tie selects exactly one sample", "[kernel]") {
    const Kernel k = of_kind(KernelKind::nearest);
    CHECK(k.value(-0.5) == 1.0);
    CHECK(k.value(0.5) == 0.0);
    CHECK(k.value(0.0) == 1.0);
    CHECK(k.derivative(0.2) == 0.0);
}

TEST_CASE("partition of unity", "[kernel]") {
    // Each sum has at most 2 * radius terms, each rounded to a few eps: 1e-12 is generous, while a
    // wrong piece or coefficient breaks the sum by O(0.01) or more. The grid holds 0 and the tie 0.5.
    for (const Kernel& k : all_kernels()) {
        if (k.kind == KernelKind::lanczos) continue;
        INFO(k.spec());
        double worst = 0.0;
        for (int s = 0; s < 1000; ++s) {
            const double x = s / 1000.0;
            worst = std::max(worst, std::abs(reconstruct(k, x, [](double) { return 1.0; }) - 1.0));
        }
        CHECK(worst < 1e-12);
    }
    // Lanczos-3 is not normalised: its sums ripple by at most 0.0057 (measured on this grid), and
    // radius 1 ripples by 0.19, so the 0.006 bound would catch a wrong window or radius.
    double worst = 0.0;
    for (int s = 0; s < 1000; ++s) {
        const double x = s / 1000.0;
        worst = std::max(worst, std::abs(reconstruct(lanczos(3), x, [](double) { return 1.0; }) - 1.0));
    }
    CHECK(worst < 0.006);
    CHECK(worst > 1e-3);
}

TEST_CASE("linear reproduces lines, Catmull-Rom reproduces quadratics, other a do not", "[kernel]") {
    // Values up to about 20 summed over 4 terms: rounding stays below 1e-13, so 1e-12.
    const auto line = [](double x) { return 3.0 * x - 2.0; };
    const auto quadratic = [](double x) { return 2.0 * x * x - 3.0 * x + 0.5; };
    for (int s = 0; s < 100; ++s) {
        const double x = s / 100.0;
        CHECK(std::abs(reconstruct(of_kind(KernelKind::linear), x, line) - line(x)) < 1e-12);
        CHECK(std::abs(reconstruct(cubic(-0.5), x, quadratic) - quadratic(x)) < 1e-12);
    }
    // With a = -0.75 the weights at x = 0.5 give x^2 as 0.5 + 0.5 a = 0.125 instead of 0.25.
    const auto square = [](double x) { return x * x; };
    CHECK(std::abs(reconstruct(cubic(-0.75), 0.5, square) - 0.25) > 1e-3);
    CHECK(std::abs(reconstruct(cubic(-0.5), 0.5, square) - 0.25) < 1e-12);
}

TEST_CASE("derivatives match central differences away from the knots", "[kernel]") {
    // h = 2^-20 (about 1e-6) and x on the 2^-20 grid, so x +- h are exact. Central difference error:
    // h^2 |k'''| / 6 (truncation; |k'''| <= 12 for the cubics, 3 for beta3, below 100 for Lanczos)
    // plus 2 * (4 roundings of eps/2 on the intermediate size S of value()) / (2h); S is 3 + 8|a| for
    // the cubic's Horner pieces, 2 otherwise. About 2e-9 (up to 2e-8 for a = -2); a wrong derivative
    // piece is off by 1e-2 or more.
    const double h = std::ldexp(1.0, -20);
    for (const Kernel& k : all_kernels()) {
        INFO(k.spec());
        const double size = k.kind == KernelKind::cubic ? 3.0 + 8.0 * std::abs(k.a) : 2.0;
        const double tolerance = h * h * 100.0 / 6.0 + 4.0 * eps * size / h;
        // Knots: where a piece ends (integers; +-0.5 for nearest; +-radius for Lanczos).
        const auto near_knot = [&](double x) {
            const double t = std::abs(x);
            if (k.kind == KernelKind::nearest) return std::abs(t - 0.5) < 10 * h;
            if (k.kind == KernelKind::lanczos) return std::abs(t - k.radius) < 10 * h;
            return std::abs(t - std::round(t)) < 10 * h;
        };
        std::vector<double> xs{5e-4, -5e-4, 0.999e-3, 1.001e-3, 2e-3, -2e-3};  // Lanczos series switch
        for (double x = -k.support() - 0.3; x < k.support() + 0.3; x += 0.0173) xs.push_back(x);
        for (double x : xs) {
            x = std::ldexp(std::round(std::ldexp(x, 20)), -20);
            if (near_knot(x)) continue;
            INFO("x = " << x);
            const double fd = (k.value(x + h) - k.value(x - h)) / (2.0 * h);
            CHECK(std::abs(k.derivative(x) - fd) < tolerance);
        }
    }
    CHECK(lanczos(3).derivative(0.0) == 0.0);
}

TEST_CASE("cubic derivative is continuous at the knots", "[kernel]") {
    // One-sided limits at distance d differ by at most 2 d max|k''| <= 2e-9 * 12; a wrong piece of
    // the docs/methods.md 4.1 formula jumps by O(|a|). The value at the knot equals both limits likewise.
    const double d = 1e-9;
    for (double a : cubic_params) {
        const Kernel k = cubic(a);
        for (double knot : {-2.0, -1.0, 0.0, 1.0, 2.0}) {
            INFO(k.spec() << " knot " << knot);
            const double left = k.derivative(knot - d), right = k.derivative(knot + d);
            CHECK(std::abs(left - right) < 1e-7);
            CHECK(std::abs(k.derivative(knot) - left) < 1e-7);
        }
        // r'(1) = a (r0'(1) = 0, r1'(1) = 1): the slope at the first knot is the parameter itself.
        CHECK(k.derivative(1.0) == Approx(a).epsilon(1e-14));
    }
}

TEST_CASE("kernel_spectrum: closed forms, docs/methods.md 4.6 and numerical transforms", "[kernel]") {
    SECTION("cubic magnitude at pi is 48 / pi^4 whatever a") {
        // A handful of double operations: relative error a few eps, 1e-14.
        for (double a : cubic_params)
            CHECK(std::abs(kernel_spectrum(cubic(a), pi)) == Approx(48.0 / std::pow(pi, 4)).epsilon(1e-14));
    }
    SECTION("R(0) = 1: unit integral") {
        // Series / exact limit at 0: 1 to rounding (1e-15).
        for (const Kernel& k : all_kernels()) {
            if (k.kind == KernelKind::lanczos) continue;
            INFO(k.spec());
            CHECK(std::abs(kernel_spectrum(k, 0.0) - 1.0) < 1e-15);
            CHECK(std::abs(kernel_spectrum(k, 1e-7) - 1.0) < 1e-13);
        }
        // Truncated Lanczos-3 integrates to 0.99706 (measured), not exactly 1.
        CHECK(std::abs(kernel_spectrum(lanczos(3), 0.0) - 1.0) < 0.003);
    }
    SECTION("linear, bspline3 and nearest match their closed forms") {
        // sinc^2(w/2) = 2 (1 - cos w) / w^2; the right side loses eps / w^2 relative, under 1e-14 here.
        for (double w : {0.5, 1.0, 2.0, pi, 5.0, 12.0}) {
            INFO("w = " << w);
            const double tri = 2.0 * (1.0 - std::cos(w)) / (w * w);
            CHECK(kernel_spectrum(of_kind(KernelKind::linear), w) == Approx(tri).epsilon(1e-13).margin(1e-15));
            CHECK(kernel_spectrum(of_kind(KernelKind::bspline3), w) == Approx(tri * tri).epsilon(1e-13).margin(1e-15));
            CHECK(kernel_spectrum(of_kind(KernelKind::nearest), w) == Approx(2.0 * std::sin(w / 2.0) / w).epsilon(1e-14));
            // Numeric transforms of value(): Simpson with h = 2.5e-4 errs by < 1e-12 for these smooth pieces.
            CHECK(std::abs(kernel_spectrum(of_kind(KernelKind::linear), w) -
                           numeric_spectrum(of_kind(KernelKind::linear), w)) < 1e-10);
            CHECK(std::abs(kernel_spectrum(of_kind(KernelKind::bspline3), w) -
                           numeric_spectrum(of_kind(KernelKind::bspline3), w)) < 1e-10);
        }
    }
    SECTION("cubic closed form (docs/methods.md 4.6) matches numerical integration of value()") {
        // Simpson, h = 2.5e-4, |f''''| <= about (w + 6)^4 * 3: error below 1e-11 for w <= 9; 1e-10.
        // The omegas straddle the series / closed-form switch at |w| = 1.
        for (double a : cubic_params)
            for (double w : {1e-6, 0.3, 0.999, 1.001, 2.0, pi, 5.0, 9.0, -2.5}) {
                INFO("a = " << a << " w = " << w);
                CHECK(std::abs(kernel_spectrum(cubic(a), w) - numeric_spectrum(cubic(a), w)) < 1e-10);
            }
    }
    SECTION("lanczos quadrature matches a brute-force transform") {
        // Brute force: Simpson, h = 1e-4, |f''''| <= (pi (1 + 1/R) + |w|)^4 < 1e5, so its error is below
        // R h^4 1e5 / 180 < 3e-13; the library's Gauss-Legendre sum is good to about 1e-13. Hence 1e-11.
        for (int r : {2, 3, 5})
            for (double w : {0.0, 1.0, pi, 2.0 * pi, 10.0, -4.0}) {
                INFO("radius " << r << " w = " << w);
                CHECK(std::abs(kernel_spectrum(lanczos(r), w) - numeric_spectrum(lanczos(r), w, 10000)) < 1e-11);
            }
    }
}

TEST_CASE("bspline3_prefilter makes the cubic B-spline interpolate, along strided beams", "[kernel]") {
    // Coefficients are bounded by 3 max|x| (the l1 norm of the inverse filter, 6|z| / (1 - |z|)^2 = 3),
    // so float storage costs at most 3 * 2^-24 max|x| per knot and the 1e-8 causal truncation another
    // ~1e-8: 1e-6 relative is well above both and far below any filter error.
    for (std::size_t n : {1u, 2u, 3u, 7u, 64u}) {
        INFO("n = " << n);
        const std::size_t beams = 3;
        SECTION("interleaved beams, sample stride 3, n = " + std::to_string(n)) {
            std::vector<float> data = random_samples(n * beams, 7u + unsigned(n));
            const std::vector<float> original = data;
            bspline3_prefilter(data.data(), n, 3, beams, 1);
            for (std::size_t b = 0; b < beams; ++b) {
                std::vector<double> c(n);
                double scale = 0.0;
                for (std::size_t j = 0; j < n; ++j) {
                    c[j] = data[b + 3 * j];
                    scale = std::max(scale, std::abs(double(original[b + 3 * j])));
                }
                for (std::size_t j = 0; j < n; ++j)
                    CHECK(std::abs(bspline_at_knot(c, j) - original[b + 3 * j]) < 1e-6 * scale);
            }
            if (n == 1) CHECK(data == original);
        }
        SECTION("contiguous beams with untouched padding, n = " + std::to_string(n)) {
            const std::size_t stride = n + 2;
            std::vector<float> data = random_samples(stride * beams, 11u + unsigned(n));
            const std::vector<float> original = data;
            bspline3_prefilter(data.data(), n, 1, beams, std::ptrdiff_t(stride));
            for (std::size_t b = 0; b < beams; ++b) {
                const std::vector<double> c(data.begin() + b * stride, data.begin() + b * stride + n);
                double scale = 0.0;
                for (std::size_t j = 0; j < n; ++j) scale = std::max(scale, std::abs(double(original[b * stride + j])));
                for (std::size_t j = 0; j < n; ++j)
                    CHECK(std::abs(bspline_at_knot(c, j) - original[b * stride + j]) < 1e-6 * scale);
                CHECK(data[b * stride + n] == original[b * stride + n]);
                CHECK(data[b * stride + n + 1] == original[b * stride + n + 1]);
            }
        }
        SECTION("a constant stays constant, n = " + std::to_string(n)) {
            std::vector<float> data(n, 2.5f);
            bspline3_prefilter(data.data(), n, 1, 1, 0);
            for (float c : data) CHECK(std::abs(c - 2.5) < 1e-6 * 2.5);
        }
    }
}

TEST_CASE("parse_kernel reads the grammar and round-trips spec()", "[kernel]") {
    CHECK(cubic(-0.5).spec() == "cubic:-0.5");
    CHECK(lanczos(3).spec() == "lanczos:3");
    CHECK(of_kind(KernelKind::bspline3).spec() == "bspline3");
    CHECK(of_kind(KernelKind::linear).spec() == "linear");
    CHECK(of_kind(KernelKind::nearest).spec() == "nearest");

    std::vector<Kernel> ks = all_kernels();
    ks.push_back(cubic(0.1));  // not exactly representable: spec() must still read back bit-exact
    ks.push_back(cubic(-1.0 / 3.0));
    ks.push_back(lanczos(16));
    for (const Kernel& k : ks) {
        INFO(k.spec());
        const Kernel back = parse_kernel(k.spec());
        CHECK(back.kind == k.kind);
        if (k.kind == KernelKind::cubic) CHECK(back.a == k.a);
        if (k.kind == KernelKind::lanczos) CHECK(back.radius == k.radius);
        CHECK(back.spec() == k.spec());
    }
    // Defaults when the parameter is left out.
    CHECK(parse_kernel("cubic").a == -0.5);
    CHECK(parse_kernel("lanczos").radius == 3);
    CHECK(parse_kernel("cubic:-0.75").a == -0.75);

    CHECK_THROWS_WITH(parse_kernel("sinc"),
                      "unknown kernel 'sinc' (nearest, linear, cubic[:a], lanczos[:radius], bspline3)");
    for (const char* bad : {"cubic:x", "lanczos:0", "sinc", "lanczos:17", "lanczos:2.5", "cubic:", "cubic:nan",
                            "cubic:1x", "linear:1", "", "Cubic"}) {
        INFO(bad);
        CHECK_THROWS_AS(parse_kernel(bad), std::invalid_argument);
    }
    CHECK_THROWS_WITH(parse_kernel("lanczos:0"), Catch::Contains("1..16"));
    CHECK_THROWS_WITH(parse_kernel("cubic:x"), Catch::Contains("not a number"));
}
