// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/gradient_estimators.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <stdexcept>

#include "libresample/fft_plan_cache.hpp"
#include "libresample/kernels.hpp"
#include "libresample/parallel_for.hpp"

namespace fovea::gradient {
namespace {

constexpr double pi = std::numbers::pi;

double sinc(double w) { return w == 0.0 ? 1.0 : std::sin(w) / w; }  // unnormalised, docs/methods.md 4.6
double tent(double u) { return std::max(0.0, 1.0 - std::abs(u)); }

// Whole-sample mirror (x[-i] = x[i], x[n-1+i] = x[n-1-i]), periodic with period 2(n-1).
inline std::ptrdiff_t mirror(std::ptrdiff_t i, std::ptrdiff_t n) {
    if (i >= 0 && i < n) return i;
    if (n == 1) return 0;
    const std::ptrdiff_t period = 2 * (n - 1);
    i %= period;
    if (i < 0) i += period;
    return i < n ? i : period - i;
}

// Keys cubic derivative r'(u) (docs/methods.md 4.1), signed u.
inline double keys_derivative(double a, double u) {
    const double t = std::abs(u);
    const double s = u < 0.0 ? -1.0 : 1.0;
    if (t <= 1.0) return s * ((6.0 * t - 6.0) * t + a * (3.0 * t - 2.0) * t);
    if (t <= 2.0) return s * a * ((3.0 * t - 10.0) * t + 8.0);
    return 0.0;
}
double bspline3_derivative(double u) {
    const double t = std::abs(u);
    const double s = u < 0.0 ? -1.0 : 1.0;
    if (t < 1.0) return s * t * (1.5 * t - 2.0);
    if (t < 2.0) return -s * (2.0 - t) * (2.0 - t) / 2.0;
    return 0.0;
}

// Taps of one axis: sample offsets (already times the axis stride, mirrored) and the value and
// derivative weights of those samples for a position x on that axis.
template <int M>
struct AxisTaps {
    std::array<std::ptrdiff_t, M> offset;
    std::array<double, M> w, d;
};

template <int M>
void set_offsets(AxisTaps<M>& taps, std::ptrdiff_t first, std::ptrdiff_t n, std::ptrdiff_t stride) {
    for (int k = 0; k < M; ++k) taps.offset[k] = mirror(first + k, n) * stride;
}

// Cubic weights: taps floor(x)-1 .. floor(x)+2, u_k = x - n_k = t + 1 - k, as polynomials in t
// (branch-free): r(t+1) = a t (t-1)^2, r(t), r(1-t), r(2-t) = a (1-t) t^2 from docs/methods.md 4.1's
// pieces; the derivative weights r'(u_k) are their t-derivatives.
void keys_taps(double a, double x, std::ptrdiff_t n, std::ptrdiff_t stride, AxisTaps<4>& taps) {
    const double f = std::floor(x), t = x - f, s = 1.0 - t;
    set_offsets(taps, std::ptrdiff_t(f) - 1, n, stride);
    const double t2 = t * t, s2 = s * s;
    taps.w = {a * t * s2, ((a + 2.0) * t - (a + 3.0)) * t2 + 1.0, ((a + 2.0) * s - (a + 3.0)) * s2 + 1.0, a * s * t2};
    taps.d = {a * s * (1.0 - 3.0 * t), (3.0 * (a + 2.0) * t - 2.0 * (a + 3.0)) * t,
              -(3.0 * (a + 2.0) * s - 2.0 * (a + 3.0)) * s, a * t * (2.0 - 3.0 * t)};
}

// Cubic B-spline weights as polynomials in t (the derivative weights are their t-derivatives).
void bspline_taps(double x, std::ptrdiff_t n, std::ptrdiff_t stride, AxisTaps<4>& taps) {
    const double f = std::floor(x), t = x - f, s = 1.0 - t, t2 = t * t, t3 = t2 * t;
    set_offsets(taps, std::ptrdiff_t(f) - 1, n, stride);
    taps.w = {s * s * s / 6.0, (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0, (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0, t3 / 6.0};
    taps.d = {-s * s / 2.0, 1.5 * t2 - 2.0 * t, -1.5 * t2 + t + 0.5, t2 / 2.0};
}

struct Linear {
    std::ptrdiff_t i0, i1;
    double w0, w1;
};
// Linear interpolation taps of position x on an axis of n samples (stride applied by the caller).
inline Linear linear_taps(double x, std::ptrdiff_t n) {
    const double f = std::floor(x), t = x - f;
    const std::ptrdiff_t i = std::ptrdiff_t(f);
    return {mirror(i, n), mirror(i + 1, n), 1.0 - t, t};
}

double kaiser(double alpha, double p, double half_length) {
    const double r = p / half_length;
    return std::cyl_bessel_i(0.0, alpha * std::sqrt(std::max(0.0, 1.0 - r * r))) / std::cyl_bessel_i(0.0, alpha);
}

// The grid filter of the grid-based estimators as h(m) at offsets m (D f(i) = sum_n f(n) h(i - n)).
struct GridFilter {
    std::vector<double> position, weight;
};
GridFilter grid_filter(const EstimatorSpec& spec) {
    GridFilter g;
    if (spec.kind == EstimatorKind::intermediate) {
        g.position = {-0.5, 0.5};
        g.weight = {1.0, -1.0};
        return g;
    }
    const std::vector<double> taps = odd_filter_taps(spec);
    for (int p = 1; p <= int(taps.size()); ++p) {
        g.position.push_back(-p), g.weight.push_back(taps[p - 1]);
        g.position.push_back(p), g.weight.push_back(-taps[p - 1]);
    }
    return g;
}

// Cardinal cubic B-spline coefficients of a unit impulse: sqrt(3) z^|m|, z = sqrt(3) - 2; below
// 1e-17 beyond |m| = 30.
constexpr int bspline_cardinal_reach = 30;
double bspline_cardinal_coefficient(int m) {
    return std::sqrt(3.0) * std::pow(std::sqrt(3.0) - 2.0, std::abs(m));
}

}  // namespace

const std::vector<std::string>& estimator_names() {
    static const std::vector<std::string> names{"central", "intermediate", "cubic-deriv", "bspline3-deriv",
                                                "ideal-trunc", "goss", "spectral"};
    return names;
}

EstimatorKind parse_estimator_kind(std::string_view name) {
    const auto& names = estimator_names();
    for (std::size_t i = 0; i < names.size(); ++i)
        if (names[i] == name) return EstimatorKind(i);
    std::string all;
    for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown gradient estimator '" + std::string(name) + "' (one of " + all + ")");
}

const char* estimator_kind_name(EstimatorKind kind) { return estimator_names()[std::size_t(kind)].c_str(); }

std::string estimator_label(const EstimatorSpec& spec) {
    auto number = [](double v) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g", v);
        return std::string(buf);
    };
    std::string label = estimator_kind_name(spec.kind);
    if (spec.kind == EstimatorKind::cubic_deriv) label += " a=" + number(spec.a);
    if (spec.kind == EstimatorKind::ideal_trunc) label += " w=" + std::to_string(spec.width);
    if (spec.kind == EstimatorKind::goss) label += " alpha=" + number(spec.alpha);
    if (spec.kind == EstimatorKind::spectral && spec.boundary == SpectralBoundary::periodic) label += " periodic";
    return label;
}

void check_spec(const EstimatorSpec& spec) {
    if (spec.kind == EstimatorKind::cubic_deriv && !std::isfinite(spec.a))
        throw std::invalid_argument("cubic-deriv: the parameter a must be finite");
    if (spec.kind == EstimatorKind::ideal_trunc && spec.width != 4 && spec.width != 6 && spec.width != 10)
        throw std::invalid_argument("ideal-trunc: width must be 4, 6 or 10, not " + std::to_string(spec.width));
    if (spec.kind == EstimatorKind::goss && !(spec.alpha >= 0.0 && std::isfinite(spec.alpha)))
        throw std::invalid_argument("goss: alpha must be finite and >= 0");
}

std::vector<double> ideal_trunc_taps(int width) {
    const int half = width / 2;
    std::vector<double> h(std::size_t(std::max(0, half)));
    for (int p = 1; p <= half; ++p) h[std::size_t(p - 1)] = (p % 2 ? 1.0 : -1.0) / p * (p == half ? 0.5 : 1.0);
    return h;
}

std::vector<double> odd_filter_taps(const EstimatorSpec& spec) {
    switch (spec.kind) {
    case EstimatorKind::central: return {0.5};
    case EstimatorKind::goss: {
        const auto g = goss_taps(spec.alpha);
        return {g.begin(), g.end()};
    }
    case EstimatorKind::ideal_trunc: return ideal_trunc_taps(spec.width);
    default: return {};
    }
}

std::array<double, 3> goss_taps(double alpha) {
    std::array<double, 3> g{};
    double moment = 0.0;
    for (int p = 1; p <= 3; ++p) {
        g[p - 1] = (p % 2 ? 1.0 : -1.0) / p * kaiser(alpha, p, 3.0);
        moment += 2.0 * p * g[p - 1];
    }
    for (double& v : g) v /= moment;
    return g;
}

// ---- GradientField ----

GradientField::GradientField(const Volume& volume, const EstimatorSpec& spec, fft::PlanCache* plans, int threads)
    : spec_(spec), volume_(&volume) {
    check_spec(spec);
    if (volume.samples.size() != volume.geometry.voxel_count())
        throw std::invalid_argument("GradientField: sample count does not match the geometry");
    const Geometry& g = volume.geometry;
    const Mat3 inverse_transpose = transpose(inverse(g.direction));
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) index_to_physical_gradient_[r][c] = inverse_transpose[r][c] / g.spacing[c];

    grid_taps_ = odd_filter_taps(spec);
    if (spec.kind == EstimatorKind::bspline3_deriv) {
        coefficients_ = volume;
        const std::size_t nx = g.size[0], ny = g.size[1], nz = g.size[2];
        float* c = coefficients_.samples.data();
        bspline3_prefilter(c, nx, 1, ny * nz, std::ptrdiff_t(nx));
        for (std::size_t k = 0; k < nz; ++k) bspline3_prefilter(c + k * nx * ny, ny, std::ptrdiff_t(nx), nx, 1);
        bspline3_prefilter(c, nz, std::ptrdiff_t(nx * ny), nx * ny, 1);
    } else if (spec.kind == EstimatorKind::spectral) {
        if (!plans) throw std::invalid_argument("GradientField: the spectral estimator needs an FFT plan cache");
        spectral_gradient_ = spectral_gradient(volume, *plans, threads, spec.boundary);
    }
}

Vec3 GradientField::to_physical(const Vec3& index_gradient) const {
    return multiply(index_to_physical_gradient_, index_gradient);
}

ValueGradient GradientField::at_physical(const Vec3& point) const {
    ValueGradient vg = at_index(volume_->geometry.physical_to_index(point));
    vg.gradient = to_physical(vg.gradient);
    return vg;
}

double GradientField::trilinear_at_index(const Vec3& x) const {
    const Index3& n = volume_->geometry.size;
    const Linear lx = linear_taps(x[0], n[0]), ly = linear_taps(x[1], n[1]), lz = linear_taps(x[2], n[2]);
    const float* f = volume_->samples.data();
    const std::ptrdiff_t sy = n[0], sz = n[0] * n[1];
    auto row = [&](std::ptrdiff_t j, std::ptrdiff_t k) {
        const float* r = f + j * sy + k * sz;
        return lx.w0 * r[lx.i0] + lx.w1 * r[lx.i1];
    };
    return lz.w0 * (ly.w0 * row(ly.i0, lz.i0) + ly.w1 * row(ly.i1, lz.i0)) +
           lz.w1 * (ly.w0 * row(ly.i0, lz.i1) + ly.w1 * row(ly.i1, lz.i1));
}

double GradientField::value_at_index(const Vec3& x) const {
    switch (spec_.kind) {
    case EstimatorKind::cubic_deriv:
    case EstimatorKind::bspline3_deriv: return separable_at(x, false).value;
    default: return trilinear_at_index(x);
    }
}

ValueGradient GradientField::at_index(const Vec3& x) const {
    switch (spec_.kind) {
    case EstimatorKind::central:
    case EstimatorKind::goss:
    case EstimatorKind::ideal_trunc: return grid_filter_at(x, true);
    case EstimatorKind::intermediate: return intermediate_at(x);
    case EstimatorKind::spectral: return spectral_at(x);
    case EstimatorKind::cubic_deriv:
    case EstimatorKind::bspline3_deriv: return separable_at(x, true);
    }
    return {};
}

// [BLM] X-XI: one pass over the M^3 samples. Each x-beam gives its interpolated value and its
// x-derivative from the same loads (M^2 x-convolutions of each kind); the y stage combines the
// values with the y weights and y-derivative weights and the x-derivatives with the y weights; the
// z stage finishes value, d/dx, d/dy with the z weights and d/dz from the y-stage values. For
// M = 4: 16 + 4 + 1 = 21 convolutions for the value alone, 16 + 4 + 1 (x) + 4 + 1 (y) + 1 (z) =
// 27 more for the gradient.
ValueGradient GradientField::separable_at(const Vec3& x, bool want_gradient) const {
    constexpr int M = 4;
    const Index3& n = volume_->geometry.size;
    const std::ptrdiff_t sy = n[0], sz = n[0] * n[1];
    AxisTaps<M> tx, ty, tz;
    if (spec_.kind == EstimatorKind::cubic_deriv) {
        keys_taps(spec_.a, x[0], n[0], 1, tx);
        keys_taps(spec_.a, x[1], n[1], sy, ty);
        keys_taps(spec_.a, x[2], n[2], sz, tz);
    } else {
        bspline_taps(x[0], n[0], 1, tx);
        bspline_taps(x[1], n[1], sy, ty);
        bspline_taps(x[2], n[2], sz, tz);
    }
    const float* f = spec_.kind == EstimatorKind::bspline3_deriv ? coefficients_.samples.data() : volume_->samples.data();
    ValueGradient out;
    if (!want_gradient) {
        double value = 0.0;
        for (int c = 0; c < M; ++c) {
            double vy = 0.0;
            for (int b = 0; b < M; ++b) {
                const float* row = f + ty.offset[b] + tz.offset[c];
                double vx = 0.0;
                for (int a = 0; a < M; ++a) vx += tx.w[a] * row[tx.offset[a]];
                vy += ty.w[b] * vx;
            }
            value += tz.w[c] * vy;
        }
        out.value = value;
        return out;
    }
    double value = 0.0, gx = 0.0, gy = 0.0, gz = 0.0;
    for (int c = 0; c < M; ++c) {
        double vy = 0.0, dxy = 0.0, dyy = 0.0;
        for (int b = 0; b < M; ++b) {
            const float* row = f + ty.offset[b] + tz.offset[c];
            double vx = 0.0, dx = 0.0;
            for (int a = 0; a < M; ++a) {
                const double s = row[tx.offset[a]];
                vx += tx.w[a] * s;
                dx += tx.d[a] * s;
            }
            vy += ty.w[b] * vx;
            dyy += ty.d[b] * vx;
            dxy += ty.w[b] * dx;
        }
        value += tz.w[c] * vy;
        gx += tz.w[c] * dxy;
        gy += tz.w[c] * dyy;
        gz += tz.d[c] * vy;
    }
    out.value = value;
    out.gradient = {gx, gy, gz};
    return out;
}

// Central / Goss: the discrete filter at the 8 voxels around x, trilinearly interpolated.
ValueGradient GradientField::grid_filter_at(const Vec3& x, bool want_gradient) const {
    const Index3& n = volume_->geometry.size;
    const std::ptrdiff_t N[3] = {std::ptrdiff_t(n[0]), std::ptrdiff_t(n[1]), std::ptrdiff_t(n[2])};
    const std::ptrdiff_t stride[3] = {1, N[0], N[0] * N[1]};
    const float* f = volume_->samples.data();
    std::ptrdiff_t base[3];
    double t[3];
    for (int a = 0; a < 3; ++a) {
        const double fl = std::floor(x[a]);
        base[a] = std::ptrdiff_t(fl);
        t[a] = x[a] - fl;
    }
    ValueGradient out;
    const int P = int(grid_taps_.size());
    bool interior = true;
    for (int a = 0; a < 3; ++a) interior = interior && base[a] - P >= 0 && base[a] + 1 + P < N[a];
    if (interior && want_gradient) {
        // No mirroring needed: the 8 corners and their filter taps are all inside.
        const float* corner0 = f + base[0] + base[1] * stride[1] + base[2] * stride[2];
        for (int corner = 0; corner < 8; ++corner) {
            const int bx = corner & 1, by = (corner >> 1) & 1, bz = (corner >> 2) & 1;
            const double w = (bx ? t[0] : 1.0 - t[0]) * (by ? t[1] : 1.0 - t[1]) * (bz ? t[2] : 1.0 - t[2]);
            const float* c = corner0 + bx + by * stride[1] + bz * stride[2];
            out.value += w * c[0];
            for (int a = 0; a < 3; ++a) {
                double g = 0.0;
                for (int p = 1; p <= P; ++p) g += grid_taps_[p - 1] * (double(c[p * stride[a]]) - double(c[-p * stride[a]]));
                out.gradient[a] += w * g;
            }
        }
        return out;
    }
    for (int corner = 0; corner < 8; ++corner) {
        std::ptrdiff_t idx[3];
        double w = 1.0;
        for (int a = 0; a < 3; ++a) {
            const int bit = (corner >> a) & 1;
            idx[a] = base[a] + bit;
            w *= bit ? t[a] : 1.0 - t[a];
        }
        if (w == 0.0) continue;
        std::ptrdiff_t lin = 0;
        for (int a = 0; a < 3; ++a) lin += mirror(idx[a], N[a]) * stride[a];
        out.value += w * f[lin];
        if (!want_gradient) continue;
        for (int a = 0; a < 3; ++a) {
            const std::ptrdiff_t rest = lin - mirror(idx[a], N[a]) * stride[a];
            double g = 0.0;
            for (int p = 1; p <= P; ++p)
                g += grid_taps_[p - 1] * (double(f[rest + mirror(idx[a] + p, N[a]) * stride[a]]) -
                                          double(f[rest + mirror(idx[a] - p, N[a]) * stride[a]]));
            out.gradient[a] += w * g;
        }
    }
    return out;
}

// Intermediate differences live on the half-voxels along their axis: component a at
// (i + 1/2) is f(i + 1) - f(i); trilinear interpolation on that staggered grid.
ValueGradient GradientField::intermediate_at(const Vec3& x) const {
    const Index3& n = volume_->geometry.size;
    const std::ptrdiff_t N[3] = {std::ptrdiff_t(n[0]), std::ptrdiff_t(n[1]), std::ptrdiff_t(n[2])};
    const std::ptrdiff_t stride[3] = {1, N[0], N[0] * N[1]};
    const float* f = volume_->samples.data();
    ValueGradient out;
    out.value = trilinear_at_index(x);
    bool interior = true;
    for (int a = 0; a < 3; ++a) interior = interior && x[a] >= 1.0 && x[a] < double(N[a]) - 2.0;
    for (int axis = 0; axis < 3; ++axis) {
        std::ptrdiff_t base[3];
        double t[3];
        for (int a = 0; a < 3; ++a) {
            const double xa = a == axis ? x[a] - 0.5 : x[a];
            const double fl = std::floor(xa);
            base[a] = std::ptrdiff_t(fl);
            t[a] = xa - fl;
        }
        double g = 0.0;
        if (interior) {
            // All 8 staggered corners and both samples of each difference lie inside: no mirroring.
            const float* c0 = f + base[0] + base[1] * stride[1] + base[2] * stride[2];
            const std::ptrdiff_t s = stride[axis];
            for (int corner = 0; corner < 8; ++corner) {
                const int bx = corner & 1, by = (corner >> 1) & 1, bz = (corner >> 2) & 1;
                const double w = (bx ? t[0] : 1.0 - t[0]) * (by ? t[1] : 1.0 - t[1]) * (bz ? t[2] : 1.0 - t[2]);
                const float* c = c0 + bx + by * stride[1] + bz * stride[2];
                g += w * (double(c[s]) - double(c[0]));
            }
            out.gradient[axis] = g;
            continue;
        }
        for (int corner = 0; corner < 8; ++corner) {
            double w = 1.0;
            std::ptrdiff_t rest = 0, i = 0;
            for (int a = 0; a < 3; ++a) {
                const int bit = (corner >> a) & 1;
                w *= bit ? t[a] : 1.0 - t[a];
                if (a == axis) i = base[a] + bit;
                else rest += mirror(base[a] + bit, N[a]) * stride[a];
            }
            if (w == 0.0) continue;
            g += w * (double(f[rest + mirror(i + 1, N[axis]) * stride[axis]]) -
                      double(f[rest + mirror(i, N[axis]) * stride[axis]]));
        }
        out.gradient[axis] = g;
    }
    return out;
}

ValueGradient GradientField::spectral_at(const Vec3& x) const {
    const Index3& n = volume_->geometry.size;
    const Linear lx = linear_taps(x[0], n[0]), ly = linear_taps(x[1], n[1]), lz = linear_taps(x[2], n[2]);
    const std::ptrdiff_t sy = n[0], sz = n[0] * n[1];
    auto trilinear = [&](const float* f) {
        auto row = [&](std::ptrdiff_t j, std::ptrdiff_t k) {
            const float* r = f + j * sy + k * sz;
            return lx.w0 * r[lx.i0] + lx.w1 * r[lx.i1];
        };
        return lz.w0 * (ly.w0 * row(ly.i0, lz.i0) + ly.w1 * row(ly.i1, lz.i0)) +
               lz.w1 * (ly.w0 * row(ly.i0, lz.i1) + ly.w1 * row(ly.i1, lz.i1));
    };
    ValueGradient out;
    out.value = trilinear(volume_->samples.data());
    for (int a = 0; a < 3; ++a) out.gradient[a] = trilinear(spectral_gradient_[a].samples.data());
    return out;
}

// ---- Whole volumes ----

std::array<Volume, 3> spectral_gradient(const Volume& volume, fft::PlanCache& plans, int threads, SpectralBoundary boundary) {
    const Geometry& g = volume.geometry;
    const Index3& n = g.size;
    const std::ptrdiff_t stride[3] = {1, std::ptrdiff_t(n[0]), std::ptrdiff_t(n[0] * n[1])};
    std::array<Volume, 3> out;
    for (int axis = 0; axis < 3; ++axis) {
        out[axis] = Volume(g);
        const std::size_t len = n[axis];
        if (len < 2) continue;  // no variation along a single sample
        const std::size_t period = boundary == SpectralBoundary::periodic ? len : 2 * len - 2;
        const fft::Layout layout{{{std::ptrdiff_t(period), 1, 1}}, {}};
        const fft::Plan& forward = plans.r2c(layout);
        const fft::Plan& inverse = plans.c2r(layout);
        const std::size_t bins = fft::half_length(period);
        // omega of bin b: 2 pi b / period; the Nyquist bin of an even period has no odd (real)
        // derivative: 0. The 1/period undoes FFTW's unnormalised round trip.
        std::vector<double> multiplier(bins);
        for (std::size_t b = 0; b < bins; ++b)
            multiplier[b] = (period % 2 == 0 && b == period / 2) ? 0.0 : 2.0 * pi * double(b) / double(period) / double(period);
        const std::size_t beams = g.voxel_count() / len;
        const std::size_t workers = worker_count(beams, threads);
        std::vector<AlignedVector<float>> real(workers, AlignedVector<float>(period)), result(workers, AlignedVector<float>(period));
        std::vector<fft::ComplexVector> spectrum(workers, fft::ComplexVector(bins));
        const float* in = volume.samples.data();
        float* dst = out[axis].samples.data();
        parallel_for_worker(beams, threads, [&](std::size_t beam, std::size_t w) {
            // First sample of the beam: the other two indices from `beam`, x fastest.
            std::ptrdiff_t base;
            if (axis == 0) base = std::ptrdiff_t(beam * n[0]);
            else if (axis == 1) base = std::ptrdiff_t(beam % n[0]) + std::ptrdiff_t(beam / n[0]) * stride[2];
            else base = std::ptrdiff_t(beam);
            float* r = real[w].data();
            for (std::size_t j = 0; j < len; ++j) r[j] = in[base + std::ptrdiff_t(j) * stride[axis]];
            for (std::size_t j = len; j < period; ++j) r[j] = r[period - j];  // whole-sample mirror
            forward.execute(r, spectrum[w].data());
            for (std::size_t b = 0; b < bins; ++b) {
                const fft::Complex c = spectrum[w][b];
                const double m = multiplier[b];
                spectrum[w][b] = fft::Complex(float(-m * c.imag()), float(m * c.real()));  // i omega c
            }
            inverse.execute(spectrum[w].data(), result[w].data());
            for (std::size_t j = 0; j < len; ++j) dst[base + std::ptrdiff_t(j) * stride[axis]] = result[w][j];
        });
    }
    return out;
}

GridGradient gradient_on_grid(const GradientField& field, const Geometry& grid, const GridGradientRequest& request,
                              int threads) {
    GridGradient out;
    out.geometry = grid;
    if (request.vectors) out.vectors.assign(3 * grid.voxel_count(), 0.0f);
    if (request.magnitude) out.magnitude = Volume(grid);
    const bool same_grid = grid == field.geometry();
    parallel_for(grid.size[2], threads, [&](std::size_t k) {
        for (std::size_t j = 0; j < grid.size[1]; ++j)
            for (std::size_t i = 0; i < grid.size[0]; ++i) {
                const Vec3 index{double(i), double(j), double(k)};
                ValueGradient vg;
                if (same_grid) {
                    vg = field.at_index(index);
                    vg.gradient = field.to_physical(vg.gradient);
                } else {
                    vg = field.at_physical(grid.index_to_physical(index));
                }
                const std::size_t at = i + grid.size[0] * (j + grid.size[1] * k);
                if (request.vectors)
                    for (int a = 0; a < 3; ++a) out.vectors[3 * at + a] = float(vg.gradient[a]);
                if (request.magnitude) out.magnitude.samples[at] = float(norm(vg.gradient));
            }
    });
    return out;
}

// ---- Responses ----

double effective_kernel(const EstimatorSpec& spec, double u) {
    switch (spec.kind) {
    case EstimatorKind::central:
    case EstimatorKind::intermediate:
    case EstimatorKind::goss:
    case EstimatorKind::ideal_trunc: {
        const GridFilter g = grid_filter(spec);
        double k = 0.0;
        for (std::size_t m = 0; m < g.position.size(); ++m) k += g.weight[m] * tent(u - g.position[m]);
        return k;
    }
    case EstimatorKind::cubic_deriv: return keys_derivative(spec.a, u);
    case EstimatorKind::bspline3_deriv: {
        double k = 0.0;
        for (int m = -bspline_cardinal_reach; m <= bspline_cardinal_reach; ++m)
            k += bspline_cardinal_coefficient(m) * bspline3_derivative(u - m);
        return k;
    }
    case EstimatorKind::spectral: throw std::logic_error("effective_kernel: the spectral estimator has no finite kernel");
    }
    return 0.0;
}

double effective_support(const EstimatorSpec& spec) {
    switch (spec.kind) {
    case EstimatorKind::central: return 2.0;
    case EstimatorKind::intermediate: return 1.5;
    case EstimatorKind::goss: return 4.0;
    case EstimatorKind::cubic_deriv: return 2.0;
    case EstimatorKind::bspline3_deriv: return bspline_cardinal_reach + 2.0;
    case EstimatorKind::ideal_trunc: return spec.width / 2.0 + 1.0;
    case EstimatorKind::spectral: break;
    }
    throw std::logic_error("effective_support: the spectral estimator has no finite kernel");
}

namespace {
// The grid filter's response |sum_m h(m) exp(-i w m)| (odd filters: 2 |sum_{m>0} h(-m) sin(w m)|).
double grid_response(const EstimatorSpec& spec, double w) {
    const GridFilter g = grid_filter(spec);
    std::complex<double> sum = 0.0;
    for (std::size_t m = 0; m < g.position.size(); ++m) sum += g.weight[m] * std::exp(std::complex<double>(0.0, -w * g.position[m]));
    return std::abs(sum);
}
// w wrapped into [-pi, pi): the on-grid response of the periodic ideal derivative.
double saw(double w) { return w - 2.0 * pi * std::floor((w + pi) / (2.0 * pi)); }
}  // namespace

double continuous_response(const EstimatorSpec& spec, double w) {
    const double s2 = sinc(w / 2.0) * sinc(w / 2.0);
    switch (spec.kind) {
    case EstimatorKind::central:
    case EstimatorKind::intermediate:
    case EstimatorKind::goss:
    case EstimatorKind::ideal_trunc: return grid_response(spec, w) * s2;
    case EstimatorKind::cubic_deriv: return std::abs(w * kernel_spectrum(Kernel{KernelKind::cubic, spec.a, 3}, w));
    case EstimatorKind::bspline3_deriv: return std::abs(w) * s2 * s2 * 3.0 / (2.0 + std::cos(w));
    case EstimatorKind::spectral: return std::abs(saw(w)) * s2;
    }
    return 0.0;
}

double sampled_response(const EstimatorSpec& spec, double w, double offset) {
    if (spec.kind == EstimatorKind::spectral) {
        // Grid filter saw(w) then linear interpolation at offset t: (1 - t) + t exp(i w).
        const std::complex<double> lerp = (1.0 - offset) + offset * std::exp(std::complex<double>(0.0, w));
        return std::abs(saw(w)) * std::abs(lerp);
    }
    const double reach = effective_support(spec);
    std::complex<double> sum = 0.0;
    for (int n = int(std::floor(offset - reach)) - 1; n <= int(std::ceil(offset + reach)) + 1; ++n)
        sum += effective_kernel(spec, offset - n) * std::exp(std::complex<double>(0.0, -w * n));
    return std::abs(sum);
}

}  // namespace fovea::gradient
