// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Gradient estimators (docs/methods.md 4.6, [BLM]): value and gradient of a sampled volume at any
// continuous position, in physical units (per mm), and the frequency responses of each filter.
//
// Every estimator is a 1-D derivative filter along one axis times 1-D interpolation along the
// other two (separable), so D f(x) = sum_n f(n) k(x - n) along the derivative axis:
// - central, intermediate, goss, ideal-trunc: a discrete derivative on the grid (central
//   [1/2, 0, -1/2] at the voxels; intermediate [1, -1] at the half-voxels; Goss's windowed filter
//   and the truncated ideal derivative at the voxels), then trilinear interpolation of those grid
//   gradients to the position ([BLM] "classical" scheme; for ideal-trunc [BLM]'s own construction
//   between voxels: the on-grid filter, then the interpolation filter).
// - cubic-deriv: the derivative of the Keys cubic (docs/methods.md 4.1) along the axis, the cubic across.
// - bspline3-deriv: the same with the cubic B-spline on prefiltered coefficients (interpolating).
// - spectral: i*omega by FFT along each axis (the 3-D transform's multiplier depends on one
//   frequency only, so 1-D r2c/c2r per beam is the same operator), on the periodic beam or on its
//   whole-sample mirror extension (length 2n-2); exact at the voxels for trigonometric
//   polynomials below Nyquist of that period; trilinearly interpolated off the grid.
// Outside the grid samples are mirrored about the first and last voxel (as bspline3_prefilter).
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "libresample/volume.hpp"

namespace fovea::fft {
class PlanCache;
}

namespace fovea::gradient {

enum class EstimatorKind { central, intermediate, cubic_deriv, bspline3_deriv, ideal_trunc, goss, spectral };
// spectral: how each beam is made periodic. mirror (f[-j] = f[j], f[n-1+j] = f[n-1-j]) avoids the
// jump between the ends of non-periodic data; periodic is exact for data periodic on the grid.
enum class SpectralBoundary { mirror, periodic };

struct EstimatorSpec {
    EstimatorKind kind = EstimatorKind::cubic_deriv;
    double a = -0.5;     // cubic-deriv: Keys parameter
    int width = 6;       // ideal-trunc: 4, 6 or 10 (taps |p| <= width / 2)
    double alpha = 4.0;  // goss: Kaiser window parameter
    SpectralBoundary boundary = SpectralBoundary::mirror;  // spectral
};

// The names of --estimator, in order: central, intermediate, cubic-deriv, bspline3-deriv,
// ideal-trunc, goss, spectral.
const std::vector<std::string>& estimator_names();
// Throws std::invalid_argument for an unknown name; parameters keep their defaults.
EstimatorKind parse_estimator_kind(std::string_view name);
const char* estimator_kind_name(EstimatorKind kind);
// A label with the parameters that matter: "cubic-deriv a=-0.5", "ideal-trunc w=6", "goss alpha=4".
std::string estimator_label(const EstimatorSpec& spec);
// Throws std::invalid_argument naming the problem (width not 4/6/10, alpha < 0, non-finite a).
void check_spec(const EstimatorSpec& spec);

// Goss's filter on the grid: taps g_1..g_3 of D f(i) = sum_p g_p (f(i+p) - f(i-p)).
// g_p = (-1)^(p+1)/p (the derivative of sinc at the integers, "cos(pi x)/x") times the Kaiser
// window I0(alpha sqrt(1 - (p/3)^2)) / I0(alpha) of the 7-tap FIR (p = -3..3), then scaled so
// that 2 sum p g_p = 1 (the response has slope 1 at omega = 0: exact on ramps).
std::array<double, 3> goss_taps(double alpha);
// The truncated ideal derivative on the grid: h_1..h_L of D f(i) = sum_p h_p (f(i+p) - f(i-p)),
// L = width / 2, h_p = (-1)^(p+1)/p (the derivative of sinc at the integers) with the end tap at half
// weight (rect = 1/2 at |x| = L). Its response 2 sum h_p sin(p w) is the sawtooth's Fourier series
// cut at L terms, the last halved, which makes 2 sum p h_p = 1 exactly (exact on ramps).
std::vector<double> ideal_trunc_taps(int width);
// The taps h_1.. of the odd grid filter of central ({1/2}), goss and ideal-trunc; empty otherwise.
std::vector<double> odd_filter_taps(const EstimatorSpec& spec);

struct ValueGradient {
    double value = 0.0;
    Vec3 gradient{0.0, 0.0, 0.0};
};

class GradientField {
public:
    // Keeps a reference to `volume` (it must outlive the field) except for bspline3-deriv
    // (own prefiltered coefficients) and spectral (own gradient volumes, made with `plans`,
    // which must then be given; `threads` parallelises the multiplications).
    GradientField(const Volume& volume, const EstimatorSpec& spec, fft::PlanCache* plans = nullptr, int threads = 1);

    const EstimatorSpec& spec() const { return spec_; }
    const Geometry& geometry() const { return volume_->geometry; }

    // At a continuous index position; the gradient is d/d(index) (per voxel).
    ValueGradient at_index(const Vec3& index) const;
    // The value reconstruction this estimator pairs with, alone (the cost baseline of [BLM]):
    // trilinear for the grid-based estimators, the cubic / B-spline otherwise.
    double value_at_index(const Vec3& index) const;
    // Trilinear interpolation of the samples (the same surface for every estimator).
    double trilinear_at_index(const Vec3& index) const;

    // Per-voxel gradient to per-mm: D^-T diag(1/spacing) g (= D diag(1/spacing) g for the usual
    // orthonormal direction matrices).
    Vec3 to_physical(const Vec3& index_gradient) const;
    // At a physical point (mm); gradient per mm.
    ValueGradient at_physical(const Vec3& point) const;

private:
    ValueGradient grid_filter_at(const Vec3& index, bool want_gradient) const;
    ValueGradient intermediate_at(const Vec3& index) const;
    ValueGradient spectral_at(const Vec3& index) const;
    ValueGradient separable_at(const Vec3& index, bool want_gradient) const;

    EstimatorSpec spec_;
    const Volume* volume_;
    Volume coefficients_;                       // bspline3-deriv
    std::array<Volume, 3> spectral_gradient_;   // spectral, per voxel
    std::vector<double> grid_taps_;             // central / goss / ideal-trunc: h_1..h_P
    Mat3 index_to_physical_gradient_{};
};

// Whole-volume spectral gradient on the grid (per voxel, x fastest, one volume per axis): along
// each axis, every beam (mirror-extended or not) goes through a 1-D r2c, times i*omega (0 at the
// Nyquist bin of even lengths), c2r. Axes of size 1 get 0. Plans from `plans`, made once per axis.
std::array<Volume, 3> spectral_gradient(const Volume& volume, fft::PlanCache& plans, int threads,
                                        SpectralBoundary boundary = SpectralBoundary::mirror);

// Gradients (per mm) at every voxel centre of `grid` (any grid in the same physical space).
struct GridGradientRequest {
    bool vectors = true;     // the three components, interleaved
    bool magnitude = false;  // |gradient|
};
struct GridGradient {
    Geometry geometry;
    AlignedVector<float> vectors;  // (gx, gy, gz) per voxel, x fastest; empty unless requested
    Volume magnitude;              // on `geometry`; empty unless requested
};
GridGradient gradient_on_grid(const GradientField& field, const Geometry& grid, const GridGradientRequest& request,
                              int threads);

// ---- Frequency responses (magnitudes) ----
// The estimator's effective 1-D derivative kernel k(u): along the derivative axis
// D f(x) = sum_n f(n) k(x - n). For the grid-based estimators it is the discrete filter convolved
// with the linear interpolation kernel; spectral has no finite kernel (throws std::logic_error;
// its sampled_response is computed in closed form).
double effective_kernel(const EstimatorSpec& spec, double u);
// Half-width of effective_kernel's support (bspline3-deriv: where |k| < 1e-12 beyond).
double effective_support(const EstimatorSpec& spec);
// |H(omega)| of the continuous effective kernel (closed forms: central sin(w) sinc^2(w/2),
// intermediate 2 sin(w/2) sinc^2(w/2), goss and ideal-trunc G(w) sinc^2(w/2), cubic
// w R(w), bspline3 w sinc^4(w/2) 3/(2 + cos w), spectral saw(w) sinc^2(w/2) with saw(w) = w on
// |w| < pi, periodic (its grid filter times the trilinear interpolation it uses off the grid)).
// The ideal is omega on |omega| < pi and 0 beyond.
double continuous_response(const EstimatorSpec& spec, double omega);
// |sum_n k(t - n) exp(-i omega n)|: the discrete filter that produces derivatives at positions
// offset by t from the grid ([BLM] Figs. 7-10); t = 0 gives the on-grid filter.
double sampled_response(const EstimatorSpec& spec, double omega, double offset);

}  // namespace fovea::gradient
