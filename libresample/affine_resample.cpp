// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/affine_resample.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "libresample/kernels.hpp"
#include "libresample/parallel_for.hpp"
#include "libresample/spatial_axis.hpp"

namespace fovea {
namespace {

constexpr double degree = std::numbers::pi / 180.0;

Mat3 scaled_direction(const Geometry& g) {
    Mat3 m = g.direction;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m[i][j] *= g.spacing[j];
    return m;
}

// Continuous input index of output index (i, j, k); one expression so that the spatial path and the
// fill mask classify every sample identically.
inline Vec3 input_position(const IndexAffine& map, std::size_t i, std::size_t j, std::size_t k) {
    const double u0 = double(i), u1 = double(j), u2 = double(k);
    const Mat3& l = map.linear;
    return {l[0][0] * u0 + l[0][1] * u1 + l[0][2] * u2 + map.offset[0], l[1][0] * u0 + l[1][1] * u1 + l[1][2] * u2 + map.offset[1],
            l[2][0] * u0 + l[2][1] * u1 + l[2][2] * u2 + map.offset[2]};
}

inline bool inside(const Vec3& v, const Index3& n) {
    for (int a = 0; a < 3; ++a)
        if (!(v[a] >= -0.5 && v[a] < double(n[a]) - 0.5)) return false;
    return true;
}

std::size_t clamp_index(long long i, std::size_t n) {
    return std::size_t(std::clamp<long long>(i, 0, (long long)n - 1));
}

// Per axis: taps input indices and weights of one kernel at position t.
struct Taps {
    std::array<std::size_t, 4> index{};
    std::array<float, 4> weight{};
    int count = 0;
};

Taps kernel_taps(const Kernel& kernel, double t, std::size_t n, bool clamp_boundary) {
    Taps taps;
    if (kernel.kind == KernelKind::nearest) {
        taps.count = 1;
        taps.index[0] = clamp_index((long long)std::floor(t + 0.5), n);
        taps.weight[0] = 1.0f;
        return taps;
    }
    const double support = kernel.support();
    const long long lowest = (long long)std::floor(t - support) + 1;
    const int count = int(2.0 * std::ceil(support));
    for (int q = 0; q < count; ++q) {
        const long long i = lowest + q;
        taps.index[std::size_t(q)] = clamp_boundary ? clamp_index(i, n) : mirror_index(std::ptrdiff_t(i), n);
        taps.weight[std::size_t(q)] = float(kernel.value(t - double(i)));
    }
    taps.count = count;
    return taps;
}

Volume prefiltered(const Volume& in) {
    Volume c = in;
    const Index3 n = in.size();
    const std::ptrdiff_t sx = 1, sy = std::ptrdiff_t(n[0]), sz = std::ptrdiff_t(n[0] * n[1]);
    for (std::size_t k = 0; k < n[2]; ++k) bspline3_prefilter(c.samples.data() + k * sz, n[0], sx, n[1], sy);
    for (std::size_t k = 0; k < n[2]; ++k) bspline3_prefilter(c.samples.data() + k * sz, n[1], sy, n[0], sx);
    bspline3_prefilter(c.samples.data(), n[2], sz, n[0] * n[1], 1);
    return c;
}

// Trilinear with edge samples clamped (ITK's LinearInterpolateImageFunction), written out: the generic
// kernel loop costs 3x here.
float linear_at(const Volume& src, const Vec3& v) {
    const Index3& n = src.size();
    std::size_t lo[3], hi[3];
    double d[3];
    for (int a = 0; a < 3; ++a) {
        const double f = std::floor(v[a]);
        d[a] = v[a] - f;
        lo[a] = clamp_index((long long)f, n[a]);
        hi[a] = clamp_index((long long)f + 1, n[a]);
    }
    const float* s = src.samples.data();
    const std::size_t sy = n[0], sz = n[0] * n[1];
    auto line = [&](std::size_t y, std::size_t z) {
        const float* p = s + y * sy + z * sz;
        return (1.0 - d[0]) * p[lo[0]] + d[0] * p[hi[0]];
    };
    const double z0 = (1.0 - d[1]) * line(lo[1], lo[2]) + d[1] * line(hi[1], lo[2]);
    const double z1 = (1.0 - d[1]) * line(lo[1], hi[2]) + d[1] * line(hi[1], hi[2]);
    return float((1.0 - d[2]) * z0 + d[2] * z1);
}

float kernel_at(const Volume& src, const Kernel& kernel, const Vec3& v, bool clamp_boundary) {
    const Index3& n = src.size();
    const Taps tx = kernel_taps(kernel, v[0], n[0], clamp_boundary);
    const Taps ty = kernel_taps(kernel, v[1], n[1], clamp_boundary);
    const Taps tz = kernel_taps(kernel, v[2], n[2], clamp_boundary);
    double sum = 0.0;
    for (int c = 0; c < tz.count; ++c) {
        double plane = 0.0;
        for (int b = 0; b < ty.count; ++b) {
            const float* line = &src.samples[src.linear_index(0, ty.index[std::size_t(b)], tz.index[std::size_t(c)])];
            double s = 0.0;
            for (int a = 0; a < tx.count; ++a) s += double(tx.weight[std::size_t(a)]) * line[tx.index[std::size_t(a)]];
            plane += double(ty.weight[std::size_t(b)]) * s;
        }
        sum += double(tz.weight[std::size_t(c)]) * plane;
    }
    return float(sum);
}

// Interpolates inside the input and writes `fill` outside; returns the count of inside samples.
std::size_t resample_spatial(const Volume& input, const IndexAffine& map, Volume& out, AffineMethod method, float fill,
                             int threads) {
    Kernel kernel;
    switch (method) {
        case AffineMethod::nearest: kernel.kind = KernelKind::nearest; break;
        case AffineMethod::linear: kernel.kind = KernelKind::linear; break;
        case AffineMethod::cubic: kernel = parse_kernel("cubic:-0.5"); break;
        case AffineMethod::bspline3: kernel.kind = KernelKind::bspline3; break;
        case AffineMethod::freq: throw std::logic_error("resample_spatial: freq is not a kernel");
    }
    const bool clamp_boundary = method == AffineMethod::nearest || method == AffineMethod::linear;
    const Volume coefficients = kernel.needs_prefilter() ? prefiltered(input) : Volume{};
    const Volume& src = kernel.needs_prefilter() ? coefficients : input;
    const Index3 n = input.size();
    const Index3 out_size = out.size();
    std::vector<std::size_t> inside_per_row(out_size[1] * out_size[2], 0);
    parallel_for(out_size[1] * out_size[2], threads, [&](std::size_t row) {
        const std::size_t j = row % out_size[1], k = row / out_size[1];
        float* dst = &out.samples[out.linear_index(0, j, k)];
        std::size_t count = 0;
        for (std::size_t i = 0; i < out_size[0]; ++i) {
            const Vec3 v = input_position(map, i, j, k);
            if (!inside(v, n)) {
                dst[i] = fill;
                continue;
            }
            ++count;
            if (method == AffineMethod::linear) {
                dst[i] = linear_at(src, v);
            } else if (method == AffineMethod::nearest) {
                dst[i] = src.at(clamp_index((long long)std::floor(v[0] + 0.5), n[0]), clamp_index((long long)std::floor(v[1] + 0.5), n[1]),
                                clamp_index((long long)std::floor(v[2] + 0.5), n[2]));
            } else {
                dst[i] = kernel_at(src, kernel, v, clamp_boundary);
            }
        }
        inside_per_row[row] = count;
    });
    std::size_t inside_count = 0;
    for (std::size_t c : inside_per_row) inside_count += c;
    return inside_count;
}

}  // namespace

AffineTransform centred_transform(const Mat3& a, const Vec3& centre, const Vec3& translation) {
    return {a, centre + translation - multiply(a, centre)};
}

AffineTransform inverse(const AffineTransform& t) {
    const Mat3 inv = inverse(t.matrix);
    return {inv, -1.0 * multiply(inv, t.offset)};
}

AffineTransform compose(const AffineTransform& outer, const AffineTransform& inner) {
    return {multiply(outer.matrix, inner.matrix), multiply(outer.matrix, inner.offset) + outer.offset};
}

Mat3 rotation_zyx(double ax, double ay, double az) {
    const double cx = std::cos(ax * degree), sx = std::sin(ax * degree);
    const double cy = std::cos(ay * degree), sy = std::sin(ay * degree);
    const double cz = std::cos(az * degree), sz = std::sin(az * degree);
    const Mat3 rx{{{1, 0, 0}, {0, cx, -sx}, {0, sx, cx}}};
    const Mat3 ry{{{cy, 0, sy}, {0, 1, 0}, {-sy, 0, cy}}};
    const Mat3 rz{{{cz, -sz, 0}, {sz, cz, 0}, {0, 0, 1}}};
    return multiply(rz, multiply(ry, rx));
}

Mat3 axis_angle_rotation(const Vec3& axis, double degrees) {
    if (!(norm(axis) > 0.0)) throw std::invalid_argument("rotation axis has zero length");
    const Vec3 k = normalized(axis);
    const double c = std::cos(degrees * degree), s = std::sin(degrees * degree), t = 1.0 - c;
    return {{{c + t * k[0] * k[0], t * k[0] * k[1] - s * k[2], t * k[0] * k[2] + s * k[1]},
             {t * k[1] * k[0] + s * k[2], c + t * k[1] * k[1], t * k[1] * k[2] - s * k[0]},
             {t * k[2] * k[0] - s * k[1], t * k[2] * k[1] + s * k[0], c + t * k[2] * k[2]}}};
}

IndexAffine index_space_map(const Geometry& input, const Geometry& output, const AffineTransform& t) {
    const Mat3 to_input_index = inverse(scaled_direction(input));
    return {multiply(to_input_index, multiply(t.matrix, scaled_direction(output))),
            multiply(to_input_index, t.apply(output.origin) - input.origin)};
}

Geometry bounding_grid(const Geometry& input, const AffineTransform& t, const Vec3& spacing) {
    const AffineTransform back = inverse(t);
    const Mat3 frame = inverse(input.direction);
    Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (int c = 0; c < 8; ++c) {
        const Vec3 index{c & 1 ? double(input.size[0] - 1) : 0.0, c & 2 ? double(input.size[1] - 1) : 0.0,
                         c & 4 ? double(input.size[2] - 1) : 0.0};
        const Vec3 p = multiply(frame, back.apply(input.index_to_physical(index)));
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], p[a]), hi[a] = std::max(hi[a], p[a]);
    }
    Geometry g;
    g.direction = input.direction;
    g.spacing = spacing;
    Vec3 first{};
    for (int a = 0; a < 3; ++a) {
        // 1e-6 samples of slack: an identity must give exactly the input's size.
        const double steps = std::max(0.0, std::ceil((hi[a] - lo[a]) / spacing[a] - 1e-6));
        g.size[a] = std::size_t(steps) + 1;
        first[a] = 0.5 * (lo[a] + hi[a]) - 0.5 * steps * spacing[a];
    }
    g.origin = multiply(input.direction, first);
    return g;
}

AffineMethod parse_affine_method(const std::string& name) {
    if (name == "freq") return AffineMethod::freq;
    if (name == "cubic") return AffineMethod::cubic;
    if (name == "linear") return AffineMethod::linear;
    if (name == "nearest") return AffineMethod::nearest;
    if (name == "bspline3") return AffineMethod::bspline3;
    throw std::invalid_argument("unknown method '" + name + "' (freq, cubic, linear, nearest, bspline3)");
}

const char* affine_method_name(AffineMethod m) {
    switch (m) {
        case AffineMethod::freq: return "freq";
        case AffineMethod::cubic: return "cubic";
        case AffineMethod::linear: return "linear";
        case AffineMethod::nearest: return "nearest";
        case AffineMethod::bspline3: return "bspline3";
    }
    return "?";
}

namespace {

// `consumed`: the caller's input (the same object as `input`) to free once read, or null.
Volume index_affine(const Volume& input, Volume* consumed, const IndexAffine& map, const Index3& out_size,
                    const AffineResampleOptions& options, fft::PlanCache& plans, int threads, AffineResampleReport& rep) {
    rep = {};
    const Index3 n = input.size();
    if (options.method != AffineMethod::freq) {
        if (!(std::abs(determinant(map.linear)) > 0.0)) throw std::invalid_argument("the transform's matrix is singular");
        Geometry g = input.geometry;
        g.size = out_size;
        Volume out(g);
        rep.inside_samples = resample_spatial(input, map, out, options.method, options.fill, threads);
        if (consumed) *consumed = Volume();
        return out;
    }
    std::array<bool, 3> flat{};
    for (int a = 0; a < 3; ++a) flat[a] = n[a] == 1 && out_size[a] == 1;
    rep.factorization = factor_shears(map.linear, flat);
    BeamShearFilters filters;
    filters.sinc = options.sinc;
    for (int a = 0; a < 3; ++a)  // input axis a is the permuted volume's axis target_axis[a]
        if (options.spectrum_models[a]) filters.models[rep.factorization->permutation.target_axis[a]] = &*options.spectrum_models[a];
    Volume out = consumed ? beam_shear_resample(std::move(*consumed), map.linear, map.offset, out_size, *rep.factorization,
                                                plans, threads, &rep.shear, filters)
                          : beam_shear_resample(input, map.linear, map.offset, out_size, *rep.factorization, plans,
                                                threads, &rep.shear, filters);
    // Fill outside the input (ITK IsInsideBuffer: [-0.5, n - 0.5) per axis), as the spatial path does.
    std::vector<std::size_t> inside_per_row(out_size[1] * out_size[2], 0);
    parallel_for(out_size[1] * out_size[2], threads, [&](std::size_t row) {
        const std::size_t j = row % out_size[1], k = row / out_size[1];
        std::size_t count = 0;
        for (std::size_t i = 0; i < out_size[0]; ++i) {
            if (inside(input_position(map, i, j, k), n)) ++count;
            else out.at(i, j, k) = options.fill;
        }
        inside_per_row[row] = count;
    });
    for (std::size_t c : inside_per_row) rep.inside_samples += c;
    return out;
}

}  // namespace

Volume resample_index_affine(const Volume& input, const IndexAffine& map, const Index3& out_size,
                             const AffineResampleOptions& options, fft::PlanCache& plans, int threads,
                             AffineResampleReport* report) {
    AffineResampleReport local;
    return index_affine(input, nullptr, map, out_size, options, plans, threads, report ? *report : local);
}

Volume resample_index_affine(Volume&& input, const IndexAffine& map, const Index3& out_size,
                             const AffineResampleOptions& options, fft::PlanCache& plans, int threads,
                             AffineResampleReport* report) {
    AffineResampleReport local;
    return index_affine(input, &input, map, out_size, options, plans, threads, report ? *report : local);
}

Volume resample_affine(const Volume& input, const Geometry& output, const AffineTransform& t,
                       const AffineResampleOptions& options, fft::PlanCache& plans, int threads,
                       AffineResampleReport* report) {
    Volume out = resample_index_affine(input, index_space_map(input.geometry, output, t), output.size, options, plans,
                                       threads, report);
    out.geometry = output;
    out.metadata = input.metadata;
    return out;
}

Volume resample_affine(Volume&& input, const Geometry& output, const AffineTransform& t,
                       const AffineResampleOptions& options, fft::PlanCache& plans, int threads,
                       AffineResampleReport* report) {
    const IndexAffine map = index_space_map(input.geometry, output, t);
    auto metadata = std::move(input.metadata);
    Volume out = resample_index_affine(std::move(input), map, output.size, options, plans, threads, report);
    out.geometry = output;
    out.metadata = std::move(metadata);
    return out;
}

}  // namespace fovea
