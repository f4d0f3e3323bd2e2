// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/fft_plan_cache.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <mutex>
#include <stdexcept>

namespace fovea::fft {

static_assert(sizeof(Complex) == sizeof(fftwf_complex), "std::complex<float> must be layout-compatible with fftwf_complex");

namespace {

// The one process-wide state FFTW forces on us: its planner (and plan
// destruction, and wisdom) must not run concurrently, and the threads
// library needs a one-time initialisation before any planning.
std::unique_lock<std::mutex> lock_planner() {
    static std::once_flag threads_initialised;
    std::call_once(threads_initialised, [] {
        if (fftwf_init_threads() == 0) throw std::runtime_error("fftwf_init_threads failed");
        fftwf_make_planner_thread_safe();
    });
    static std::mutex planner_mutex;
    return std::unique_lock(planner_mutex);
}

fftwf_complex* as_fftw(Complex* p) { return reinterpret_cast<fftwf_complex*>(p); }

// fftwf_malloc'd array that lives only while a plan is made.
struct ScratchArray {
    void* data;
    explicit ScratchArray(std::size_t bytes) : data(fftwf_malloc(bytes)) {
        if (data == nullptr) throw std::bad_alloc();
    }
    ~ScratchArray() { fftwf_free(data); }
    ScratchArray(const ScratchArray&) = delete;
    ScratchArray& operator=(const ScratchArray&) = delete;
};

// Largest element offset we accept, so that byte counts (elements times
// sizeof(Complex)) cannot overflow.
constexpr std::ptrdiff_t max_extent = std::numeric_limits<std::ptrdiff_t>::max() / 16;

// Elements an array must hold: 1 + sum over dims of (length - 1) * stride,
// where the complex side of r2c/c2r has the halved length in the last
// transform dim. Validates the layout on the way.
std::size_t span_of(const Layout& layout, bool input_side, bool halved) {
    std::ptrdiff_t last_offset = 0;
    auto add = [&](std::ptrdiff_t length, std::ptrdiff_t stride) {
        if (stride < 0) throw std::invalid_argument("FFT layout has a negative stride");
        if (stride > 0 && length - 1 > (max_extent - last_offset) / stride)
            throw std::invalid_argument("FFT layout spans more memory than is addressable");
        last_offset += (length - 1) * stride;
    };
    for (std::size_t d = 0; d < layout.transform.size(); ++d) {
        const Dim& dim = layout.transform[d];
        const bool last = d + 1 == layout.transform.size();
        add(halved && last ? dim.n / 2 + 1 : dim.n, input_side ? dim.in_stride : dim.out_stride);
    }
    for (const Dim& dim : layout.batch) add(dim.n, input_side ? dim.in_stride : dim.out_stride);
    return std::size_t(last_offset) + 1;
}

void check_layout(const Layout& layout) {
    if (layout.transform.empty()) throw std::invalid_argument("FFT layout has no transform dimension");
    for (const auto* dims : {&layout.transform, &layout.batch})
        for (const Dim& dim : *dims)
            if (dim.n < 1) throw std::invalid_argument("FFT layout has a length below 1");
}

std::vector<fftwf_iodim64> to_fftw(const std::vector<Dim>& dims) {
    std::vector<fftwf_iodim64> out;
    out.reserve(dims.size());
    for (const Dim& d : dims) out.push_back({d.n, d.in_stride, d.out_stride});
    return out;
}

void check_axis(int axis) {
    if (axis < 0 || axis > 2) throw std::invalid_argument("FFT axis must be 0, 1 or 2");
}

void check_shape(const Index3& shape) {
    std::size_t count = 1;
    for (std::size_t n : shape) {
        if (n == 0) throw std::invalid_argument("FFT shape has an empty axis");
        if (n > std::size_t(max_extent) / count) throw std::invalid_argument("FFT shape is too large");
        count *= n;
    }
}

Index3 contiguous_strides(const Index3& shape) { return {1, shape[0], shape[0] * shape[1]}; }

// Transform over `transform_axes` of an x-fastest volume, listed slowest
// first as FFTW wants, batched over the other axes. r2c/c2r halve
// `halved_axis`, which must be the last one listed (FFTW halves the last dim).
Layout volume_layout(Kind kind, const Index3& shape, const std::vector<int>& transform_axes, int halved_axis) {
    check_shape(shape);
    const Index3 complex_shape = kind == Kind::c2c ? shape : half_shape(shape, halved_axis);
    const Index3 real_strides = contiguous_strides(shape), complex_strides = contiguous_strides(complex_shape);
    const Index3& in_strides = kind == Kind::c2r ? complex_strides : real_strides;
    const Index3& out_strides = kind == Kind::r2c ? complex_strides : real_strides;
    auto dim = [&](int a) {
        return Dim{std::ptrdiff_t(shape[a]), std::ptrdiff_t(in_strides[a]), std::ptrdiff_t(out_strides[a])};
    };
    Layout layout;
    for (int a : transform_axes) layout.transform.push_back(dim(a));
    for (int a = 2; a >= 0; --a)
        if (std::ranges::find(transform_axes, a) == transform_axes.end()) layout.batch.push_back(dim(a));
    return layout;
}

}  // namespace

Rigor parse_rigor(std::string_view name) {
    if (name == "auto") return Rigor::automatic;
    if (name == "estimate") return Rigor::estimate;
    if (name == "measure") return Rigor::measure;
    throw std::invalid_argument("unknown FFT rigor '" + std::string(name) + "' (expected auto, estimate or measure)");
}

const char* rigor_name(Rigor rigor) {
    switch (rigor) {
        case Rigor::automatic: return "auto";
        case Rigor::estimate: return "estimate";
        case Rigor::measure: return "measure";
    }
    return "?";
}

std::size_t fast_length(std::size_t target) {
    for (std::size_t n = std::max<std::size_t>(target, 1);; ++n) {
        std::size_t r = n;
        for (std::size_t f : {2, 3, 5, 7})
            while (r % f == 0) r /= f;
        if (r == 1) return n;
    }
}

std::size_t half_length(std::size_t n) { return n / 2 + 1; }

Index3 half_shape(const Index3& real_shape, int axis) {
    check_axis(axis);
    Index3 shape = real_shape;
    shape[axis] = half_length(shape[axis]);
    return shape;
}

Layout layout_along(Kind kind, const Index3& shape, int axis) {
    check_axis(axis);
    return volume_layout(kind, shape, {axis}, axis);
}

Layout layout_2d(Kind kind, std::size_t nx, std::size_t ny) { return volume_layout(kind, {nx, ny, 1}, {1, 0}, 0); }

Layout layout_3d(Kind kind, const Index3& shape) { return volume_layout(kind, shape, {2, 1, 0}, 0); }

Layout layout_3d_in_place(const Index3& shape) {
    const std::ptrdiff_t n0 = std::ptrdiff_t(shape[0]), n1 = std::ptrdiff_t(shape[1]), n2 = std::ptrdiff_t(shape[2]);
    const std::ptrdiff_t h = n0 / 2 + 1;  // complex row length; the real row takes 2 h floats
    return {{{n2, 2 * h * n1, h * n1}, {n1, 2 * h, h}, {n0, 1, 1}}, {}};
}

Plan::~Plan() {
    if (native_ == nullptr) return;
    const auto lock = lock_planner();
    fftwf_destroy_plan(static_cast<fftwf_plan>(native_));
}

void Plan::check(Kind expected, const void* in, const void* out) const {
    if (kind_ != expected) throw std::logic_error("FFT plan executed as the wrong kind of transform");
    if (in == nullptr || out == nullptr) throw std::invalid_argument("FFT executed on a null array");
    // The new-array interface requires the alignment class of the planning
    // arrays, which were fftwf_malloc'd (alignment_of == 0).
    auto aligned = [](const void* p) { return fftwf_alignment_of(static_cast<float*>(const_cast<void*>(p))) == 0; };
    if (!aligned(in) || !aligned(out)) throw std::invalid_argument("FFT executed on an array not SIMD-aligned");
    if ((in == out) != in_place_)
        throw std::invalid_argument(in_place_ ? "in-place FFT plan executed out of place"
                                              : "out-of-place FFT plan executed in place");
}

void Plan::execute(const float* in, Complex* out) const {
    check(Kind::r2c, in, out);
    // Out-of-place r2c plans are made with FFTW_PRESERVE_INPUT, so the cast is honest.
    fftwf_execute_dft_r2c(static_cast<fftwf_plan>(native_), const_cast<float*>(in), as_fftw(out));
}

void Plan::execute(Complex* in, float* out) const {
    check(Kind::c2r, in, out);
    fftwf_execute_dft_c2r(static_cast<fftwf_plan>(native_), as_fftw(in), out);
}

void Plan::execute(const Complex* in, Complex* out) const {
    check(Kind::c2c, in, out);
    fftwf_execute_dft(static_cast<fftwf_plan>(native_), as_fftw(const_cast<Complex*>(in)), as_fftw(out));
}

PlanCache::PlanCache(int threads, Rigor rigor) : threads_(threads), rigor_(rigor) {
    if (threads < 1) throw std::invalid_argument("FFT thread count must be at least 1");
    // Constructs the planner mutex before this cache, so that it outlives the
    // cache even when the cache is a static (~Plan locks it).
    lock_planner();
}

std::size_t PlanCache::plan_count() const {
    const auto lock = lock_planner();
    return plans_.size();
}

const Plan& PlanCache::r2c(const Layout& layout, bool in_place) {
    return get(Kind::r2c, layout, in_place, Sign::forward);
}
const Plan& PlanCache::c2r(const Layout& layout, bool in_place) {
    return get(Kind::c2r, layout, in_place, Sign::backward);
}
const Plan& PlanCache::c2c(const Layout& layout, Sign sign, bool in_place) {
    return get(Kind::c2c, layout, in_place, sign);
}

const Plan& PlanCache::r2c_along(const Index3& shape, int axis) { return r2c(layout_along(Kind::r2c, shape, axis)); }
const Plan& PlanCache::c2r_along(const Index3& shape, int axis) { return c2r(layout_along(Kind::c2r, shape, axis)); }
const Plan& PlanCache::c2c_along(const Index3& shape, int axis, Sign sign, bool in_place) {
    return c2c(layout_along(Kind::c2c, shape, axis), sign, in_place);
}
const Plan& PlanCache::r2c_2d(std::size_t nx, std::size_t ny) { return r2c(layout_2d(Kind::r2c, nx, ny)); }
const Plan& PlanCache::c2r_2d(std::size_t nx, std::size_t ny) { return c2r(layout_2d(Kind::c2r, nx, ny)); }
const Plan& PlanCache::r2c_3d(const Index3& shape) { return r2c(layout_3d(Kind::r2c, shape)); }
const Plan& PlanCache::c2r_3d(const Index3& shape) { return c2r(layout_3d(Kind::c2r, shape)); }

const Plan& PlanCache::get(Kind kind, const Layout& layout, bool in_place, Sign sign) {
    check_layout(layout);
    const std::size_t input_span = span_of(layout, true, kind == Kind::c2r);
    const std::size_t output_span = span_of(layout, false, kind == Kind::r2c);
    const std::size_t input_bytes = input_span * (kind == Kind::r2c ? sizeof(float) : sizeof(Complex));
    const std::size_t output_bytes = output_span * (kind == Kind::c2r ? sizeof(float) : sizeof(Complex));

    const auto lock = lock_planner();
    Key key{kind, layout, in_place, sign, rigor_, threads_};
    if (auto found = plans_.find(key); found != plans_.end()) return *found->second;

    // Plan on scratch arrays: MEASURE overwrites them, and the caller's
    // buffers need not exist yet.
    ScratchArray input(in_place ? std::max(input_bytes, output_bytes) : input_bytes);
    std::unique_ptr<ScratchArray> separate_output;
    if (!in_place) separate_output = std::make_unique<ScratchArray>(output_bytes);
    void* output = in_place ? input.data : separate_output->data;

    const std::vector<fftwf_iodim64> dims = to_fftw(layout.transform), loops = to_fftw(layout.batch);
    const int rank = int(dims.size()), howmany = int(loops.size());
    // c2r always destroys its input in FFTW; the others must not, so that
    // execute() can take a const input.
    const unsigned preserve = (kind != Kind::c2r && !in_place) ? FFTW_PRESERVE_INPUT : 0u;
    auto make = [&](unsigned rigor_flags) -> fftwf_plan {
        const unsigned flags = rigor_flags | preserve;
        switch (kind) {
            case Kind::r2c:
                return fftwf_plan_guru64_dft_r2c(rank, dims.data(), howmany, loops.data(),
                                                 static_cast<float*>(input.data),
                                                 static_cast<fftwf_complex*>(output), flags);
            case Kind::c2r:
                return fftwf_plan_guru64_dft_c2r(rank, dims.data(), howmany, loops.data(),
                                                 static_cast<fftwf_complex*>(input.data),
                                                 static_cast<float*>(output), flags);
            case Kind::c2c:
                return fftwf_plan_guru64_dft(rank, dims.data(), howmany, loops.data(),
                                             static_cast<fftwf_complex*>(input.data),
                                             static_cast<fftwf_complex*>(output), int(sign), flags);
        }
        return nullptr;
    };

    // Everything that can throw happens before FFTW plans, so the native
    // plan cannot leak; a Plan without one destroys nothing.
    auto unplanned = std::unique_ptr<Plan>(new Plan());
    unplanned->kind_ = kind;
    unplanned->layout_ = layout;
    unplanned->in_place_ = in_place;
    unplanned->sign_ = sign;
    unplanned->input_span_ = input_span;
    unplanned->output_span_ = output_span;
    const auto slot = plans_.emplace(std::move(key), std::move(unplanned)).first;
    Plan& plan = *slot->second;

    fftwf_plan_with_nthreads(threads_);
    fftwf_plan native = nullptr;
    plan.planned_with_ = Rigor::measure;
    switch (rigor_) {
        case Rigor::automatic:
            native = make(FFTW_MEASURE | FFTW_WISDOM_ONLY);
            if (native == nullptr) {
                native = make(FFTW_ESTIMATE);
                plan.planned_with_ = Rigor::estimate;
            }
            break;
        case Rigor::estimate:
            native = make(FFTW_ESTIMATE);
            plan.planned_with_ = Rigor::estimate;
            break;
        case Rigor::measure:
            native = make(FFTW_MEASURE);
            break;
    }
    if (native == nullptr) {
        plans_.erase(slot);
        throw std::invalid_argument("FFTW cannot plan this FFT layout");
    }
    plan.native_ = native;
    return plan;
}

std::string export_wisdom() {
    const auto lock = lock_planner();
    char* text = fftwf_export_wisdom_to_string();
    if (text == nullptr) throw std::runtime_error("FFTW could not export its wisdom");
    std::string result(text);
    std::free(text);  // FFTW documents malloc'd memory here
    return result;
}

bool import_wisdom(const std::string& text) {
    const auto lock = lock_planner();
    return fftwf_import_wisdom_from_string(text.c_str()) != 0;
}

void forget_wisdom() {
    const auto lock = lock_planner();
    fftwf_forget_wisdom();
}

}  // namespace fovea::fft
