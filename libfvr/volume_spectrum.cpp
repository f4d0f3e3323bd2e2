// SPDX-License-Identifier: GPL-3.0-or-later
#include "libfvr/volume_spectrum.hpp"

#include <cmath>
#include <stdexcept>

#include "libresample/parallel_for.hpp"

namespace fovea {
namespace {

constexpr double pi = 3.14159265358979323846;

// Per-axis spatial weight for DFT index j (folded into (-N/2, N/2]).
std::vector<double> axis_weights(std::size_t n, std::size_t c, std::size_t big_n, const Kernel& kernel, const SpectrumOptions& o,
                                 bool premultiply) {
    std::vector<double> w(n, 1.0);
    for (std::size_t i = 0; i < n; ++i) {
        const double j = double(std::ptrdiff_t(i) - std::ptrdiff_t(c));
        const double omega = 2.0 * pi * j / double(big_n);
        double weight = 1.0;
        // The B-spline prefilter over bins is a circular deconvolution by [1/6, 2/3, 1/6]:
        // in space, a division by its DFT.
        const double prefilter = 2.0 / 3.0 + std::cos(omega) / 3.0;
        if (o.interp == SpectrumInterp::bspline3) weight /= prefilter;
        // Interpolating over bins multiplies the image by the kernel's transform
        // (for the prefiltered B-spline: the cardinal spline's, sinc^4 / prefilter).
        if (premultiply)
            weight /= kernel_spectrum(kernel, omega) / (o.interp == SpectrumInterp::bspline3 ? prefilter : 1.0);
        w[i] = weight;
    }
    return w;
}

}  // namespace

SpectrumInterp parse_spectrum_interp(const std::string& name) {
    if (name == "linear") return SpectrumInterp::linear;
    if (name == "cubic") return SpectrumInterp::cubic;
    if (name == "bspline3") return SpectrumInterp::bspline3;
    throw std::invalid_argument("unknown spectrum interpolation '" + name + "' (linear, cubic, bspline3)");
}

const char* spectrum_interp_name(SpectrumInterp i) {
    switch (i) {
        case SpectrumInterp::linear: return "linear";
        case SpectrumInterp::cubic: return "cubic";
        case SpectrumInterp::bspline3: return "bspline3";
    }
    return "?";
}

Kernel VolumeSpectrum::kernel() const {
    switch (options.interp) {
        case SpectrumInterp::linear: return parse_kernel("linear");
        case SpectrumInterp::cubic: return parse_kernel("cubic:-0.5");
        case SpectrumInterp::bspline3: return parse_kernel("bspline3");
    }
    return parse_kernel("cubic");
}

Vec3 VolumeSpectrum::shifted_origin() const {
    return geometry.index_to_physical({double(centre_index[0]), double(centre_index[1]), double(centre_index[2])});
}

Vec3 VolumeSpectrum::bin_of(const Vec3& q) const {
    const Vec3 per_axis = multiply(transpose(geometry.direction), q);  // cycles/mm along each index axis
    return {per_axis[0] * geometry.spacing[0] * double(padded[0]), per_axis[1] * geometry.spacing[1] * double(padded[1]),
            per_axis[2] * geometry.spacing[2] * double(padded[2])};
}

std::complex<float> VolumeSpectrum::bin(std::ptrdiff_t kx, std::ptrdiff_t ky, std::ptrdiff_t kz) const {
    const auto n0 = std::ptrdiff_t(padded[0]), n1 = std::ptrdiff_t(padded[1]), n2 = std::ptrdiff_t(padded[2]);
    const std::ptrdiff_t h = n0 / 2 + 1;
    kx = wrap_index(kx, n0);
    ky = wrap_index(ky, n1);
    kz = wrap_index(kz, n2);
    if (kx < h) return half[std::size_t(kx + h * (ky + n1 * kz))];
    // The other half by conjugate symmetry of a real signal's DFT.
    return std::conj(half[std::size_t((n0 - kx) + h * (wrap_index(-ky, n1) + n1 * wrap_index(-kz, n2)))]);
}

std::complex<double> VolumeSpectrum::sample(const Vec3& q) const {
    const Kernel k = kernel();
    const Vec3 b = bin_of(q);
    const int taps = options.interp == SpectrumInterp::linear ? 2 : 4;
    std::ptrdiff_t first[3];
    double w[3][4];
    for (int a = 0; a < 3; ++a) {
        first[a] = std::ptrdiff_t(std::floor(b[a])) - (taps / 2 - 1);
        for (int t = 0; t < taps; ++t) w[a][t] = k.value(b[a] - double(first[a] + t));
    }
    std::complex<double> sum = 0.0;
    for (int tz = 0; tz < taps; ++tz)
        for (int ty = 0; ty < taps; ++ty)
            for (int tx = 0; tx < taps; ++tx)
                sum += w[0][tx] * w[1][ty] * w[2][tz] *
                       std::complex<double>(bin(first[0] + tx, first[1] + ty, first[2] + tz));
    const double voxel = geometry.spacing[0] * geometry.spacing[1] * geometry.spacing[2] * std::abs(determinant(geometry.direction));
    return voxel * sum * std::polar(1.0, -2.0 * pi * dot(q, shifted_origin()));
}

Index3 padded_size(const Index3& n, double pad) {
    Index3 out{1, 1, 1};
    for (int a = 0; a < 3; ++a) out[a] = n[a] == 1 ? 1 : fft::fast_length(std::size_t(std::ceil(double(n[a]) * (1.0 + pad))));
    return out;
}

VolumeSpectrum compute_spectrum(const Volume& v, const SpectrumOptions& options, fft::PlanCache& plans, int threads) {
    if (!(options.pad >= 0.0) || options.pad > 4.0) throw std::invalid_argument("pad: expected a fraction in [0, 4]");
    VolumeSpectrum s;
    s.geometry = v.geometry;
    s.options = options;
    const Index3& n = v.size();
    s.padded = padded_size(n, options.pad);
    for (int a = 0; a < 3; ++a) s.centre_index[a] = n[a] / 2;
    const Kernel kernel = s.kernel();
    std::array<std::vector<double>, 3> weights;
    for (int a = 0; a < 3; ++a) weights[a] = axis_weights(n[a], s.centre_index[a], s.padded[a], kernel, options, options.premultiply[std::size_t(a)]);

    // In place: the padded real volume is written into the half spectrum's own buffer (rows of 2 (n0/2+1)
    // floats), so the transform needs one volume-sized buffer, not two.
    const std::size_t n0 = s.padded[0], n1 = s.padded[1], n2 = s.padded[2], row = 2 * (n0 / 2 + 1);
    s.half.assign((n0 / 2 + 1) * n1 * n2, fft::Complex(0.0f));
    float* padded = reinterpret_cast<float*>(s.half.data());
    parallel_for(n[2], threads, [&](std::size_t k) {
        const std::size_t pk = std::size_t(wrap_index(std::ptrdiff_t(k) - std::ptrdiff_t(s.centre_index[2]), std::ptrdiff_t(n2)));
        for (std::size_t j = 0; j < n[1]; ++j) {
            const std::size_t pj = std::size_t(wrap_index(std::ptrdiff_t(j) - std::ptrdiff_t(s.centre_index[1]), std::ptrdiff_t(n1)));
            const double wjk = weights[1][j] * weights[2][k];
            float* out = padded + row * (pj + n1 * pk);
            for (std::size_t i = 0; i < n[0]; ++i) {
                const std::size_t pi_ = std::size_t(wrap_index(std::ptrdiff_t(i) - std::ptrdiff_t(s.centre_index[0]), std::ptrdiff_t(n0)));
                out[pi_] = float(double(v.at(i, j, k)) * weights[0][i] * wjk);
            }
        }
    });
    plans.r2c(fft::layout_3d_in_place(s.padded), true).execute(padded, s.half.data());
    return s;
}

}  // namespace fovea
