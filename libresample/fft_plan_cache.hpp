// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// FFT layer (docs/methods.md 4.2): single-precision FFTW plans behind an opaque
// handle, described by a guru64-style layout and owned by a PlanCache.
//
// Conventions (those of FFTW):
// - Transforms are unnormalised: a forward then a backward transform of length
//   n (product of the transform lengths) multiplies the data by n.
// - Sign::forward computes X_k = sum_j x_j exp(-2 pi i j k / n).
// - r2c keeps the non-redundant half of the spectrum: the LAST transform dim
//   has length n/2+1 on the complex side; c2r is its inverse and takes the
//   same real lengths.
// - Arrays given to execute() must be aligned as fovea buffers are
//   (AlignedVector: 64 bytes); plans are made on scratch arrays, never on the
//   caller's data, and run on any arrays of that alignment.
#include <complex>
#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "libresample/aligned_allocator.hpp"
#include "libresample/volume.hpp"

namespace fovea::fft {

using Complex = std::complex<float>;  // layout-compatible with fftwf_complex
using ComplexVector = AlignedVector<Complex>;

// automatic: measure when wisdom makes it cheap (FFTW_MEASURE|FFTW_WISDOM_ONLY),
// otherwise estimate. measure plans for seconds on large sizes (BUILD-NOTES).
enum class Rigor { automatic, estimate, measure };
// "auto" | "estimate" | "measure"; throws std::invalid_argument otherwise.
Rigor parse_rigor(std::string_view name);
const char* rigor_name(Rigor rigor);

enum class Sign { forward = -1, backward = +1 };
enum class Kind { r2c, c2r, c2c };

// One dimension of a transform or of its batch, as in fftw_iodim64. Strides
// count elements of the respective array type (float for real arrays,
// Complex for complex ones) and must be >= 0.
struct Dim {
    std::ptrdiff_t n, in_stride, out_stride;
    auto operator<=>(const Dim&) const = default;
};

// transform: slowest-varying dim first (row-major, as FFTW); for r2c/c2r the
// n are REAL lengths and the last dim is the halved one. batch: the loops of
// independent transforms (may be empty).
struct Layout {
    std::vector<Dim> transform;
    std::vector<Dim> batch;
    auto operator<=>(const Layout&) const = default;
};

// Smallest length >= target whose prime factors are 2, 3, 5 and 7 (FFTW's fast sizes).
std::size_t fast_length(std::size_t target);

// n/2+1: complex length of a real length n after r2c.
std::size_t half_length(std::size_t n);
// Shape of the complex half spectrum of an r2c along `axis` of an x-fastest
// volume (n_axis/2+1 there, other axes unchanged). Multi-dimensional r2c
// halves x: half_shape(shape, 0).
Index3 half_shape(const Index3& real_shape, int axis);

// Batched 1-D transforms along `axis` (0, 1, 2) of an x-fastest volume of real
// shape `shape`; both arrays contiguous, the complex one of half_shape(shape,
// axis) for r2c/c2r and of `shape` for c2c.
Layout layout_along(Kind kind, const Index3& shape, int axis);
// 2-D transform of an (nx, ny) image, x fastest; complex side (nx/2+1, ny)
// for r2c/c2r.
Layout layout_2d(Kind kind, std::size_t nx, std::size_t ny);
// 3-D transform of an x-fastest volume; complex side half_shape(shape, 0) for
// r2c/c2r.
Layout layout_3d(Kind kind, const Index3& shape);
// The same for an in-place r2c/c2r: the real side's rows padded to 2 (n0/2+1) floats, so that the real volume and
// its half spectrum share one buffer of half_shape(shape, 0) complex elements.
Layout layout_3d_in_place(const Index3& shape);

class PlanCache;

class Plan {
public:
    Plan(const Plan&) = delete;
    Plan& operator=(const Plan&) = delete;
    ~Plan();

    Kind kind() const { return kind_; }
    const Layout& layout() const { return layout_; }
    bool in_place() const { return in_place_; }
    Sign sign() const { return sign_; }
    // The rigor FFTW actually planned with: estimate or measure (automatic
    // resolves to one of them).
    Rigor planned_with() const { return planned_with_; }
    // Elements the input / output arrays must hold (Complex or float).
    std::size_t input_span() const { return input_span_; }
    std::size_t output_span() const { return output_span_; }

    // Thread-safe; may run concurrently on different arrays. Throws
    // std::logic_error for the wrong kind, std::invalid_argument when an array
    // is null or not aligned like fovea buffers, or when in == out does not
    // match how the plan was made. In-place plans take in == out (for r2c/c2r
    // the same buffer, viewed as the other type).
    void execute(const float* in, Complex* out) const;    // r2c; input preserved when out of place
    void execute(Complex* in, float* out) const;          // c2r; input destroyed (FFTW c2r)
    void execute(const Complex* in, Complex* out) const;  // c2c; input preserved when out of place

private:
    friend class PlanCache;
    Plan() = default;
    void check(Kind expected, const void* in, const void* out) const;

    void* native_ = nullptr;  // fftwf_plan, opaque here so <fftw3.h> stays out of the header
    Kind kind_ = Kind::c2c;
    Layout layout_;
    bool in_place_ = false;
    Sign sign_ = Sign::forward;
    Rigor planned_with_ = Rigor::estimate;
    std::size_t input_span_ = 0, output_span_ = 0;
};

// Owns every plan it makes; a repeated request returns the same Plan, and
// references stay valid for the cache's lifetime. Safe to use from several
// threads: lookups and planning are serialised by one process-wide mutex
// (FFTW's planner is not thread-safe); executing plans is not serialised.
class PlanCache {
public:
    // threads: FFTW threads per executed transform (>= 1).
    explicit PlanCache(int threads = 1, Rigor rigor = Rigor::automatic);
    PlanCache(const PlanCache&) = delete;
    PlanCache& operator=(const PlanCache&) = delete;

    // Generic plans. Throws std::invalid_argument for an empty transform, a
    // length < 1, a negative stride, or a layout FFTW rejects.
    const Plan& r2c(const Layout& layout, bool in_place = false);
    const Plan& c2r(const Layout& layout, bool in_place = false);
    const Plan& c2c(const Layout& layout, Sign sign, bool in_place = false);

    // Convenience forms of the layouts above (out of place unless stated).
    const Plan& r2c_along(const Index3& shape, int axis);
    const Plan& c2r_along(const Index3& shape, int axis);
    const Plan& c2c_along(const Index3& shape, int axis, Sign sign, bool in_place);
    const Plan& r2c_2d(std::size_t nx, std::size_t ny);
    const Plan& c2r_2d(std::size_t nx, std::size_t ny);
    const Plan& r2c_3d(const Index3& shape);
    const Plan& c2r_3d(const Index3& shape);

    std::size_t plan_count() const;
    int threads() const { return threads_; }
    Rigor rigor() const { return rigor_; }

private:
    struct Key {
        Kind kind;
        Layout layout;
        bool in_place;
        Sign sign;
        Rigor rigor;
        int threads;
        auto operator<=>(const Key&) const = default;
    };
    const Plan& get(Kind kind, const Layout& layout, bool in_place, Sign sign);

    int threads_;
    Rigor rigor_;
    std::map<Key, std::unique_ptr<Plan>> plans_;
};

// Process-wide FFTW wisdom as text (the tools layer owns the cache file).
// The thread count is part of each wisdom entry.
std::string export_wisdom();
// false when the text is not valid wisdom.
bool import_wisdom(const std::string& text);
void forget_wisdom();

}  // namespace fovea::fft
