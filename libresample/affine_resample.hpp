// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Affine resampling in physical space with ITK ResampleImageFilter semantics
// (rotate-scaled, docs/methods.md 4.3): the transform maps OUTPUT physical points
// to INPUT physical points, x_in = matrix * y_out + offset. Anisotropic and
// oblique grids are handled by working in index space: with the grids'
// index-to-physical maps y = O_o + D_o S_o u and x = O_i + D_i S_i v, the
// continuous input index of output index u is v = L u + b with
//   L = (D_i S_i)^-1 A D_o S_o,  b = (D_i S_i)^-1 (A O_o + t - O_i).
// The frequency method factors L into beam shears of the input's index grid
// (beam_shear.hpp); the spatial methods evaluate their kernel at v directly.
// Samples whose v lies outside [-0.5, n - 0.5) on some axis (ITK's
// IsInsideBuffer) get the fill value.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "libresample/beam_shear.hpp"
#include "libresample/fft_plan_cache.hpp"
#include "libresample/shear_factorization.hpp"
#include "libresample/volume.hpp"

namespace fovea {

struct AffineTransform {
    Mat3 matrix = identity3();
    Vec3 offset{0.0, 0.0, 0.0};
    Vec3 apply(const Vec3& p) const { return multiply(matrix, p) + offset; }
};

// ITK's centred parametrisation: x = A (y - centre) + centre + translation.
AffineTransform centred_transform(const Mat3& a, const Vec3& centre, const Vec3& translation);
// Throws std::invalid_argument for a singular matrix.
AffineTransform inverse(const AffineTransform& t);
// (outer o inner)(p) = outer(inner(p)).
AffineTransform compose(const AffineTransform& outer, const AffineTransform& inner);

// Rotations in degrees. rotation_zyx: R = Rz(az) Ry(ay) Rx(ax) (x first; ITK
// Euler3DTransform with ComputeZYX on), each counter-clockwise seen from the
// positive axis (Rz turns +x toward +y). axis_angle_rotation: Rodrigues.
Mat3 rotation_zyx(double ax_degrees, double ay_degrees, double az_degrees);
Mat3 axis_angle_rotation(const Vec3& axis, double degrees);

struct IndexAffine {
    Mat3 linear = identity3();
    Vec3 offset{0.0, 0.0, 0.0};
};
IndexAffine index_space_map(const Geometry& input, const Geometry& output, const AffineTransform& t);

// The grid of the transformed input: the input's direction, `spacing`, and
// the bounding box of the input's voxel-centre corners mapped by t^-1,
// centred on that box (identity -> exactly the input grid).
Geometry bounding_grid(const Geometry& input, const AffineTransform& t, const Vec3& spacing);

enum class AffineMethod { freq, cubic, linear, nearest, bspline3 };
// "freq" | "cubic" | "linear" | "nearest" | "bspline3"; throws std::invalid_argument.
AffineMethod parse_affine_method(const std::string& name);
const char* affine_method_name(AffineMethod m);

struct AffineResampleOptions {
    AffineMethod method = AffineMethod::freq;
    float fill = 0.0f;
    // freq: no spectral window on any pass, and per INPUT axis the spectrum-matched filter's model for its first
    // pass where it magnifies (--method auto; beam_shear.hpp's BeamShearFilters after the permutation).
    bool sinc = false;
    std::array<std::optional<SpectrumModel>, 3> spectrum_models;
};

struct AffineResampleReport {
    std::optional<ShearFactorization> factorization;  // freq only
    BeamShearStats shear;
    std::size_t inside_samples = 0;  // output samples inside the input
};

// Spatial methods: nearest (round half up, ITK) and linear (trilinear, edge
// samples clamped as ITK's LinearInterpolateImageFunction), cubic (Keys
// a = -0.5) and bspline3 (prefiltered, interpolating) with a whole-sample
// mirror boundary. plans: single-threaded.
Volume resample_affine(const Volume& input, const Geometry& output, const AffineTransform& t,
                       const AffineResampleOptions& options, fft::PlanCache& plans, int threads,
                       AffineResampleReport* report = nullptr);
// The same, freeing the input as soon as nothing reads it (freq: after the first shear pass).
Volume resample_affine(Volume&& input, const Geometry& output, const AffineTransform& t,
                       const AffineResampleOptions& options, fft::PlanCache& plans, int threads,
                       AffineResampleReport* report = nullptr);

// Index-space core of resample_affine (the output gets `out_size` and no geometry).
Volume resample_index_affine(const Volume& input, const IndexAffine& map, const Index3& out_size,
                             const AffineResampleOptions& options, fft::PlanCache& plans, int threads,
                             AffineResampleReport* report = nullptr);
Volume resample_index_affine(Volume&& input, const IndexAffine& map, const Index3& out_size,
                             const AffineResampleOptions& options, fft::PlanCache& plans, int threads,
                             AffineResampleReport* report = nullptr);

}  // namespace fovea
