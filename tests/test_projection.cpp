// Projections (DESIGN.md 4.4, reference case R3): Fourier volume rendering
// (libfvr/volume_spectrum, libfvr/projection) against the exact voxel sum, the
// exact analytic head projection (DESIGN 4.7), and the ideal projection of the
// sampled volume (direct DFT summation); physical-space handling; conventions.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "libfvr/detector.hpp"
#include "libfvr/phantoms.hpp"
#include "libfvr/projection.hpp"
#include "libfvr/volume_spectrum.hpp"

using namespace fovea;

namespace {

constexpr double pi = std::numbers::pi;
using cplx = std::complex<double>;

int test_threads() { return int(std::max(2u, std::thread::hardware_concurrency())); }

Mat3 rotation_z(double degrees) {
    const double a = degrees * pi / 180.0, c = std::cos(a), s = std::sin(a);
    return {{{c, -s, 0.0}, {s, c, 0.0}, {0.0, 0.0, 1.0}}};
}

// A grid of the given size / spacing / direction whose field-of-view centre is `centre`.
Geometry centred_grid(const Index3& n, const Vec3& spacing, const Vec3& centre, const Mat3& direction = identity3()) {
    Geometry g;
    g.size = n;
    g.spacing = spacing;
    g.direction = direction;
    const Vec3 half_index{0.5 * (double(n[0]) - 1.0), 0.5 * (double(n[1]) - 1.0), 0.5 * (double(n[2]) - 1.0)};
    const Vec3 offset = multiply(direction, Vec3{half_index[0] * spacing[0], half_index[1] * spacing[1],
                                                 half_index[2] * spacing[2]});
    g.origin = centre - offset;
    return g;
}

// ||a - b||_2 / ||b||_2 over all samples, in double.
double relative_rms(const Volume& a, const Volume& b) {
    REQUIRE(a.samples.size() == b.samples.size());
    double num = 0.0, den = 0.0;
    for (std::size_t n = 0; n < a.samples.size(); ++n) {
        const double d = double(a.samples[n]) - double(b.samples[n]);
        num += d * d;
        den += double(b.samples[n]) * double(b.samples[n]);
    }
    return std::sqrt(num / den);
}

double relative_rms(const std::vector<double>& a, const Volume& b) {
    Volume v(b.geometry);
    for (std::size_t n = 0; n < a.size(); ++n) v.samples[n] = float(a[n]);
    // Compare in double, not through the float copy.
    double num = 0.0, den = 0.0;
    for (std::size_t n = 0; n < a.size(); ++n) {
        const double d = a[n] - double(b.samples[n]);
        num += d * d;
        den += double(b.samples[n]) * double(b.samples[n]);
    }
    return std::sqrt(num / den);
}

double relative_rms(const Volume& a, const std::vector<double>& b) {
    double num = 0.0, den = 0.0;
    for (std::size_t n = 0; n < b.size(); ++n) {
        const double d = double(a.samples[n]) - b[n];
        num += d * d;
        den += b[n] * b[n];
    }
    return std::sqrt(num / den);
}

double max_abs(const Volume& v) {
    double m = 0.0;
    for (float x : v.samples) m = std::max(m, std::abs(double(x)));
    return m;
}

double max_abs_difference(const Volume& a, const Volume& b) {
    REQUIRE(a.samples.size() == b.samples.size());
    double m = 0.0;
    for (std::size_t n = 0; n < a.samples.size(); ++n)
        m = std::max(m, std::abs(double(a.samples[n]) - double(b.samples[n])));
    return m;
}

// The volume's continuous-frequency DFT by direct summation, in double:
//   F(q) = V_voxel sum_i f_i exp(-2 pi i q . x_i),  x_i = origin + D S i,
// so q . x_i = q . origin + sum_a u_a i_a with u = S D^T q: separable along the index axes.
cplx direct_spectrum(const Volume& v, const Vec3& q) {
    const Geometry& g = v.geometry;
    const Vec3 along = multiply(transpose(g.direction), q);
    std::vector<cplx> e[3];
    for (int a = 0; a < 3; ++a) {
        e[a].resize(g.size[a]);
        for (std::size_t i = 0; i < g.size[a]; ++i) e[a][i] = std::polar(1.0, -2.0 * pi * along[a] * g.spacing[a] * double(i));
    }
    cplx total = 0.0;
    for (std::size_t k = 0; k < g.size[2]; ++k) {
        cplx plane = 0.0;
        for (std::size_t j = 0; j < g.size[1]; ++j) {
            const float* row = v.samples.data() + v.linear_index(0, j, k);
            cplx line = 0.0;
            for (std::size_t i = 0; i < g.size[0]; ++i) line += double(row[i]) * e[0][i];
            plane += line * e[1][j];
        }
        total += plane * e[2][k];
    }
    const double voxel = g.spacing[0] * g.spacing[1] * g.spacing[2] * std::abs(determinant(g.direction));
    return voxel * total * std::polar(1.0, -2.0 * pi * dot(q, g.origin));
}

// The ideal projection of the sampled volume: exactly what project_fourier computes with a
// perfect interpolator, i.e. the direct DFT sum at the slice frequencies
// q = m dxi axis_x + n deta axis_y of the (W' x H') grid, phase to pixel (0, 0), and the
// inverse 2-D DFT with c2r semantics (half plane m = 0..W'/2, the other half by conjugate
// symmetry, a Nyquist column counted once), cropped to the detector. Plain double O(N^3).
std::vector<double> ideal_projection(const Volume& v, const Detector& det, std::size_t wf, std::size_t hf) {
    const double p = det.pixel_mm, dxi = 1.0 / (double(wf) * p), deta = 1.0 / (double(hf) * p);
    const Vec3 p00 = det.pixel_position(0.0, 0.0);
    const std::size_t hw = wf / 2 + 1;
    std::vector<cplx> plane(hw * hf);
    for (std::size_t row = 0; row < hf; ++row) {
        const std::ptrdiff_t n = row <= hf / 2 ? std::ptrdiff_t(row) : std::ptrdiff_t(row) - std::ptrdiff_t(hf);
        for (std::size_t m = 0; m < hw; ++m) {
            const Vec3 q = (double(m) * dxi) * det.axis_x + (double(n) * deta) * det.axis_y;
            plane[m + hw * row] = direct_spectrum(v, q) * std::polar(dxi * deta, 2.0 * pi * dot(q, p00));
        }
    }
    // Along x: A(i, n) = sum_m c_m G(m, n) exp(2 pi i m i / W'), c_m = 2 except m = 0 and the Nyquist column.
    std::vector<cplx> a(det.width * hf);
    for (std::size_t row = 0; row < hf; ++row)
        for (std::size_t i = 0; i < det.width; ++i) {
            cplx s = 0.0;
            for (std::size_t m = 0; m < hw; ++m) {
                const double c = (m == 0 || (wf % 2 == 0 && m == wf / 2)) ? 1.0 : 2.0;
                s += c * plane[m + hw * row] * std::polar(1.0, 2.0 * pi * double(m * i % wf) / double(wf));
            }
            a[i + det.width * row] = s;
        }
    std::vector<double> image(det.width * det.height);
    for (std::size_t j = 0; j < det.height; ++j)
        for (std::size_t i = 0; i < det.width; ++i) {
            cplx s = 0.0;
            for (std::size_t row = 0; row < hf; ++row)
                s += a[i + det.width * row] * std::polar(1.0, 2.0 * pi * double(row * j % hf) / double(hf));
            image[i + det.width * j] = s.real();
        }
    return image;
}

struct Method {
    SpectrumInterp interp;
    double pad;
    bool premultiply;
    std::string name() const {
        std::ostringstream s;
        s << spectrum_interp_name(interp) << "/" << pad << (premultiply ? " premult" : "");
        return s.str();
    }
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// 1. Fourier slice exactness.
//
// Volume 64^3, spacing 1 mm, identity direction, centred on 0 (voxel centres at half-integers).
// View d = (1,0,0), up +z: axis_x = (0,-1,0), axis_y = (0,0,-1) (detector.hpp). A 112 x 112
// detector of 1 mm pixels centred on 0 puts pixel centres at y = 55.5 - i, z = 55.5 - j:
// exactly on voxel centres (and covers the volume's 64 mm with 24 mm to spare each side).
//
// With pad 1.0 the DFT length is N = fast_length(128) = 128 per axis. project_fourier picks
// W' = H' >= oversample (2) x 64 = 128 and wrap-free for the 112-pixel detector: 128 = N.
// The slice step is then dxi = 1/(W' p) = 1/128 cycles/mm, and bin_of(dxi axis_x) =
// N S D^T dxi axis_x = (0, -1, 0): every slice sample is an integer DFT bin (k_x = 0,
// k_y = -m, k_z = -n), where linear interpolation returns the bin itself (weights 1 and 0).
// The k_x = 0 plane of the 3-D DFT is the 2-D DFT of sum_x f(x, y, z); the phase
// exp(2 pi i q . (p00 - x_centre)) is an integer circular shift (q . to_image = -31 m / 128 -
// 31 n / 128 up to the x component, which q does not have), and the voxel volume (1) times
// dxi deta W' H' = 1. So in exact arithmetic the FVR image IS the voxel sum
//   E(i, j) = s_x sum_x f(x, y_i, z_j),  and 0 where the ray misses the volume
// (the periodic copies are 128 mm away, outside the 112 mm detector).
//
// project_raysum with step 0.5 mm: the ray along x through voxel centres sees the trilinear
// interpolant, piecewise linear in x with knots at the voxel centres, over t in [-1, n]
// (index units) split into 130 midpoint cells of 0.5 that do not straddle a knot: the
// midpoint rule is exact for linear pieces, so it also returns E exactly (in double, then
// rounded to float).
//
// Tolerances: float32 FFTs of lengths 128^3 (r2c) and 128^2 (c2r) have an RMS relative error
// of order eps_f sqrt(log2 n) ~ 6e-8 x 4.6 ~ 3e-7 and a worst case of order eps_f log2 n ~
// 1.3e-6 (relative to the signal's 2-norm); the image values are dominated by the DC term, so
// the per-pixel error relative to max|E| is of the same order. Bound 1e-5 (relative RMS and
// max abs / max|E|) leaves a margin of ~10 over the worst case. Random data (uniform [0,1))
// puts energy in every bin, so any wrong bin, phase or normalisation shows at O(1).
// The raysum is exact up to its final float rounding: |r - E| <= 2^-23 |E|.
TEST_CASE("project_fourier on an axis-aligned view with a matching FFT grid is the exact voxel sum", "[projection]") {
    const int threads = test_threads();
    const Geometry g = centred_grid({64, 64, 64}, {1.0, 1.0, 1.0}, {0.0, 0.0, 0.0});
    Volume v(g);
    std::mt19937_64 rng(20240611);
    for (float& x : v.samples) x = float(double(rng() >> 11) * 0x1.0p-53);

    const Detector det = make_detector({1.0, 0.0, 0.0}, std::nullopt, 112, 112, 1.0, {0.0, 0.0, 0.0});
    REQUIRE(det.axis_x == Vec3{0.0, -1.0, 0.0});
    REQUIRE(det.axis_y == Vec3{0.0, 0.0, -1.0});

    // The exact voxel sum at each pixel; the pixel centres must be voxel centres in y and z.
    Volume expected(det.geometry());
    std::size_t inside = 0, off_centre = 0;
    for (std::size_t j = 0; j < det.height; ++j)
        for (std::size_t i = 0; i < det.width; ++i) {
            const Vec3 idx = g.physical_to_index(det.pixel_position(double(i), double(j)));
            if (std::abs(idx[1] - std::round(idx[1])) > 1e-9 || std::abs(idx[2] - std::round(idx[2])) > 1e-9) ++off_centre;
            const long y = std::lround(idx[1]), z = std::lround(idx[2]);
            double sum = 0.0;
            if (y >= 0 && y < 64 && z >= 0 && z < 64) {
                ++inside;
                for (std::size_t x = 0; x < 64; ++x) sum += v.at(x, std::size_t(y), std::size_t(z));
            }
            expected.at(i, j, 0) = float(sum);
        }
    REQUIRE(off_centre == 0);
    REQUIRE(inside == 64 * 64);
    const double peak = max_abs(expected);

    fft::PlanCache volume_plans(threads), view_plans(1);
    const VolumeSpectrum s = compute_spectrum(v, {1.0, SpectrumInterp::linear, false}, volume_plans, threads);
    REQUIRE(s.padded == Index3{128, 128, 128});
    FourierProjectionInfo info;
    const Volume fvr = project_fourier(s, det, 2.0, view_plans, threads, &info);
    CHECK(info.fft_width == 128);
    CHECK(info.fft_height == 128);
    // The slice steps land on integer bins.
    const Vec3 bx = s.bin_of((1.0 / (double(info.fft_width) * det.pixel_mm)) * det.axis_x);
    const Vec3 by = s.bin_of((1.0 / (double(info.fft_height) * det.pixel_mm)) * det.axis_y);
    CHECK(bx == Vec3{0.0, -1.0, 0.0});
    CHECK(by == Vec3{0.0, 0.0, -1.0});
    // Integer bins: sample() is the stored bin times the voxel volume and the centre phase.
    {
        const Vec3 q = 5.0 * (1.0 / 128.0) * det.axis_x + (-7.0) * (1.0 / 128.0) * det.axis_y;
        const cplx direct = direct_spectrum(v, q);
        CHECK(std::abs(s.sample(q) - direct) < 1e-5 * std::abs(direct_spectrum(v, {0.0, 0.0, 0.0})));
    }

    const double fvr_rms = relative_rms(fvr, expected), fvr_max = max_abs_difference(fvr, expected) / peak;
    const Volume ray = project_raysum(v, det, 0.5, threads);
    double ray_excess = 0.0;
    for (std::size_t n = 0; n < ray.samples.size(); ++n)
        ray_excess = std::max(ray_excess, std::abs(double(ray.samples[n]) - double(expected.samples[n])) -
                                              0x1.0p-23 * std::abs(double(expected.samples[n])));
    WARN("slice exactness: FVR linear/1.0 vs voxel sum: relative RMS " << fvr_rms << ", max/peak " << fvr_max
                                                                        << "; raysum excess over 2^-23|E|: " << ray_excess);
    CHECK(fvr_rms < 1e-5);
    CHECK(fvr_max < 1e-5);
    CHECK(ray_excess <= 1e-9);
    CHECK(max_abs_difference(fvr, ray) / peak < 1e-5);

    // The same with pad 0.5 (N = 96 != W' = 128): the bins are no longer integers and linear
    // interpolation between them is far from exact; this shows the check above can fail.
    const VolumeSpectrum s96 = compute_spectrum(v, {0.5, SpectrumInterp::linear, false}, volume_plans, threads);
    REQUIRE(s96.padded == Index3{96, 96, 96});
    const double off_grid = relative_rms(project_fourier(s96, det, 2.0, view_plans, threads), expected);
    WARN("pad 0.5 (non-integer bins) relative RMS vs voxel sum: " << off_grid);
    CHECK(off_grid > 1e-3);
}

