#pragma once
// The padded 3-D half spectrum of a volume, computed once and reused for
// every Fourier-volume-rendering view (DESIGN.md 4.4, [W&R] II).
//
// The volume is zero-padded and stored with its centre voxel at index 0
// (circularly shifted), so dishing is symmetric about the volume centre and
// premultiplication weights stay bounded. sample(q) returns the volume's
// continuous Fourier transform at a physical frequency q (cycles/mm),
//   F(q) = V_voxel * sum_i f_i exp(-2 pi i q . x_i),
// interpolated from the DFT grid at bin k = N (S D^T q) with the chosen kernel.
#include <complex>

#include "libresample/fft_plan_cache.hpp"
#include "libresample/kernels.hpp"
#include "libresample/volume.hpp"

namespace fovea {

enum class SpectrumInterp { linear, cubic, bspline3 };
SpectrumInterp parse_spectrum_interp(const std::string& name);
const char* spectrum_interp_name(SpectrumInterp i);

struct SpectrumOptions {
    double pad = 0.2;  // fraction of each axis added as zeros (DESIGN 4.4: 0.2 with cubic)
    SpectrumInterp interp = SpectrumInterp::bspline3;  // measured 2x more accurate than cubic at pad 0.2
    // Divide the volume by the kernel's spatial transform before the FFT:
    // removes dishing, amplifies aliasing ([W&R]).
    bool premultiply = false;
};

struct VolumeSpectrum {
    Geometry geometry;  // of the volume that was transformed
    SpectrumOptions options;
    Index3 padded{1, 1, 1};        // DFT lengths N
    Index3 centre_index{0, 0, 0};  // volume index stored at DFT index 0
    fft::ComplexVector half;       // (N0/2+1, N1, N2), x fastest; bspline3: prefiltered coefficients

    Kernel kernel() const;  // the interpolation kernel over bins
    Vec3 shifted_origin() const;  // physical position of DFT index 0
    // The bin position (fractional DFT index) of physical frequency q.
    Vec3 bin_of(const Vec3& q) const;
    std::complex<float> bin(std::ptrdiff_t kx, std::ptrdiff_t ky, std::ptrdiff_t kz) const;  // any integers, conjugate-symmetric
    std::complex<double> sample(const Vec3& q) const;
};

// k mod n in [0, n): DFT indices of any sign.
inline std::ptrdiff_t wrap_index(std::ptrdiff_t k, std::ptrdiff_t n) {
    const std::ptrdiff_t r = k % n;
    return r < 0 ? r + n : r;
}

// plans may be multi-threaded (one big 3-D transform); `threads` also drives the
// padding and premultiplication loops.
VolumeSpectrum compute_spectrum(const Volume& v, const SpectrumOptions& options, fft::PlanCache& plans, int threads);

}  // namespace fovea
