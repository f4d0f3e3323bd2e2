// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/beam_shear.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "libresample/frequency_axis.hpp"
#include "libresample/parallel_for.hpp"

namespace fovea {
namespace {

// Samples read beyond the sheared support on each side of an intermediate.
constexpr double support_margin = 2.0;

struct Grid {
    std::array<long long, 3> lo{0, 0, 0};  // index of buffer sample 0 in the intermediate's coordinates
    Index3 size{1, 1, 1};
};

// A pass with its offset: w'_a = row . w + shift.
struct OffsetPass {
    BeamShearPass pass;
    double shift = 0.0;
};

Volume permuted_copy(const Volume& in, const AxisPermutation& p, int threads) {
    const Index3 n = in.size();
    Geometry g = in.geometry;
    g.size = p.permuted_size(n);
    Volume out(g, Volume::Uninitialised{});  // every sample is written below
    const Index3 m = g.size;
    // Input index v_i = flipped ? n_i - 1 - w_t : w_t with t = target_axis[i].
    parallel_for(m[2], threads, [&](std::size_t k) {
        for (std::size_t j = 0; j < m[1]; ++j)
            for (std::size_t i = 0; i < m[0]; ++i) {
                const std::array<std::size_t, 3> w{i, j, k};
                std::array<std::size_t, 3> v{};
                for (int a = 0; a < 3; ++a) {
                    const std::size_t t = w[std::size_t(p.target_axis[a])];
                    v[a] = p.flipped[a] ? n[a] - 1 - t : t;
                }
                out.at(i, j, k) = in.at(v[0], v[1], v[2]);
            }
    });
    return out;
}

// Intermediate coordinates one pass back: w' = Q w + shift e_a.
Vec3 backward(const OffsetPass& p, Vec3 w) {
    w[p.pass.axis] = dot(p.pass.row, w) + p.shift;
    return w;
}
// And forward: the w with backward(p, w) = w'.
Vec3 forward(const OffsetPass& p, Vec3 w) {
    const int a = p.pass.axis;
    double rest = w[a] - p.shift;
    for (int j = 0; j < 3; ++j)
        if (j != a) rest -= p.pass.row[j] * w[j];
    w[a] = rest / p.pass.row[a];
    return w;
}

std::vector<Vec3> box_corners(const Vec3& lo, const Vec3& hi) {
    std::vector<Vec3> c;
    for (int m = 0; m < 8; ++m) c.push_back({m & 1 ? hi[0] : lo[0], m & 2 ? hi[1] : lo[1], m & 4 ? hi[2] : lo[2]});
    return c;
}

// Samples of a grid inside a buffer: sample (i, j, k) at data[i * stride[0] + j * stride[1] + k * stride[2]].
// The intermediates share one buffer of the largest extents, so a pass runs in place.
struct StridedView {
    float* data = nullptr;
    Index3 size{1, 1, 1};
    std::array<std::ptrdiff_t, 3> stride{1, 1, 1};
};

StridedView contiguous_view(const Volume& v) {
    const Index3& n = v.size();
    return {const_cast<float*>(v.samples.data()), n, {1, std::ptrdiff_t(n[0]), std::ptrdiff_t(n[0] * n[1])}};
}

// Every beam along `axis` of `in` resampled into `out` by op, beam b shifted by offset_of(b's other coordinates).
// `in` and `out` may be the same buffer: the operator reads a batch's beams whole before it writes them, and
// batches are disjoint beams.
void apply_sheared(const StridedView& in, const StridedView& out, int axis, const FrequencyAxisResampler& op,
                   const Vec3& shear, int threads) {
    // Beams run along the first other axis within a batch (their stride), blocks along the second.
    const int o1 = axis == 0 ? 1 : 0, o2 = axis == 2 ? 1 : 2;
    const std::size_t beams = in.size[o1], blocks = in.size[o2];
    const std::size_t batch = std::max<std::size_t>(1, op.max_batch());
    const std::size_t batches = (beams + batch - 1) / batch;

    std::vector<std::unique_ptr<AxisWorkspace>> workspaces(worker_count(blocks * batches, threads));
    for (auto& ws : workspaces) ws = op.make_workspace();
    std::vector<std::vector<double>> offsets(workspaces.size(), std::vector<double>(batch));

    parallel_for_worker(blocks * batches, threads, [&](std::size_t item, std::size_t worker) {
        const std::size_t block = item / batches, first = (item % batches) * batch;
        const std::size_t count = std::min(batch, beams - first);
        std::vector<double>& off = offsets[worker];
        for (std::size_t b = 0; b < count; ++b) off[b] = shear[o1] * double(first + b) + shear[o2] * double(block);
        const std::ptrdiff_t at_in = std::ptrdiff_t(first) * in.stride[o1] + std::ptrdiff_t(block) * in.stride[o2];
        const std::ptrdiff_t at_out = std::ptrdiff_t(first) * out.stride[o1] + std::ptrdiff_t(block) * out.stride[o2];
        BeamsIn src{in.data + at_in, in.stride[axis], in.stride[o1], count};
        BeamsOut dst{out.data + at_out, out.stride[axis], out.stride[o1], count};
        op.apply_with_offsets(src, dst, *workspaces[worker], off.data());
    });
}

// The passes with their shifts; an axis no pass touches but whose grid moves gets a pure shift pass.
// Offsets d_k of intermediate k (w_k = T_k u + d_k) are the input's b_j until axis j's first pass and 0
// after; the shift of pass k is then c_k = d_{k-1,a} - row . d_k.
std::vector<OffsetPass> passes_with_shifts(const ShearFactorization& f, const Vec3& b, const Index3& m, const Index3& out_size) {
    std::vector<OffsetPass> passes;
    for (const auto& p : f.passes) passes.push_back({p, 0.0});
    for (int j = 0; j < 3; ++j) {
        const bool touched = std::any_of(passes.begin(), passes.end(), [&](const OffsetPass& p) { return p.pass.axis == j; });
        const bool flat = m[j] == 1 && out_size[j] == 1;
        if (!touched && !flat && (std::abs(b[j]) > 1e-9 || m[j] != out_size[j])) {
            BeamShearPass shift{j, {0.0, 0.0, 0.0}};
            shift.row[j] = 1.0;
            passes.push_back({shift, 0.0});
        }
    }
    const std::size_t count = passes.size();
    std::vector<Vec3> d(count + 1, b);
    for (std::size_t k = 1; k <= count; ++k) {
        d[k] = d[k - 1];
        d[k][passes[k - 1].pass.axis] = 0.0;
    }
    for (int j = 0; j < 3; ++j) d[count][j] = 0.0;  // untouched (flat) axes: the output grid is the input's
    for (std::size_t k = 1; k <= count; ++k)
        passes[k - 1].shift = d[k - 1][passes[k - 1].pass.axis] - dot(passes[k - 1].pass.row, d[k]);
    return passes;
}

// Grids of the input (0), the intermediates and the output (last); see beam_shear.hpp.
std::vector<Grid> plan_grids(const std::vector<OffsetPass>& passes, const Index3& m, const Index3& out_size) {
    const std::size_t count = passes.size();
    std::vector<Grid> grids(count + 1);
    grids[0].size = m;
    const auto support = box_corners({-0.5, -0.5, -0.5}, {double(m[0]) - 0.5, double(m[1]) - 0.5, double(m[2]) - 0.5});
    const auto needed = box_corners({0.0, 0.0, 0.0}, {double(out_size[0]) - 1, double(out_size[1]) - 1, double(out_size[2]) - 1});
    for (std::size_t k = 1; k <= count; ++k) {
        grids[k] = grids[k - 1];
        const int a = passes[k - 1].pass.axis;
        bool last = true;
        for (std::size_t later = k; later < count; ++later) last &= passes[later].pass.axis != a;
        if (last) {
            grids[k].lo[a] = 0;
            grids[k].size[a] = out_size[a];
            continue;
        }
        double s_lo = 1e300, s_hi = -1e300, n_lo = 1e300, n_hi = -1e300;
        for (Vec3 c : support) {  // the input box pushed forward through passes 1..k
            for (std::size_t q = 0; q < k; ++q) c = forward(passes[q], c);
            s_lo = std::min(s_lo, c[a]), s_hi = std::max(s_hi, c[a]);
        }
        for (Vec3 c : needed) {  // the output box pulled back through passes count..k+1
            for (std::size_t q = count; q > k; --q) c = backward(passes[q - 1], c);
            n_lo = std::min(n_lo, c[a]), n_hi = std::max(n_hi, c[a]);
        }
        const double lo = std::max(s_lo, n_lo) - support_margin, hi = std::min(s_hi, n_hi) + support_margin;
        const long long first = (long long)std::floor(lo);
        const long long last_index = std::max(first, (long long)std::ceil(hi));
        grids[k].lo[a] = first;
        grids[k].size[a] = std::size_t(last_index - first + 1);
    }
    for (int j = 0; j < 3; ++j)
        if (grids[count].size[j] != out_size[j] || grids[count].lo[j] != 0)
            throw std::logic_error("beam shear: final grid does not match the output");
    return grids;
}

// One pass: every beam along the pass axis of `in` (grid gi) into `out` (grid go; the same buffer from the
// second pass on).
void run_pass(const StridedView& in, const StridedView& out, const OffsetPass& p, const Grid& gi, const Grid& go,
              fft::PlanCache& plans, int threads, BeamShearStats& st, bool sinc, const SpectrumModel* model) {
    const int a = p.pass.axis;
    const double scale = p.pass.scale();
    // Buffer position along a of sample j of the beam at buffer coordinates i (other axes):
    // row . (go.lo + i) + shift - gi.lo[a], with i_a = j; the i-dependent part is the beam's own offset.
    double first = p.shift - double(gi.lo[a]);
    for (int j = 0; j < 3; ++j) first += p.pass.row[j] * double(go.lo[j]);
    Vec3 shear = p.pass.row;
    shear[a] = 0.0;
    FrequencyOptions options;
    options.boundary = Boundary::mirror;
    options.window = sinc ? SpectralWindow::none : default_spectral_window(1.0 / scale);
    options.beam_offsets = true;
    const AxisMap map{gi.size[a], go.size[a], first, scale};
    if (model && scale < 1.0) options.gain = spectrum_matched_gain(map, frequency_period(map.input_size, options.boundary), *model);
    const FrequencyAxisResampler op(map, options, plans);
    st.evaluation.push_back(op.uses_chirpz() ? "chirpz" : "fftw");
    st.filter.push_back(options.gain.empty() ? spectral_window_name(options.window) : "spectrum-matched");
    apply_sheared(in, out, a, op, shear, threads);
}

// The buffer's samples of `size` moved to the front, x fastest: rows only move down (the strides shrink), in order.
void compact(AlignedVector<float>& buffer, const StridedView& v) {
    const Index3& n = v.size;
    for (std::size_t k = 0; k < n[2]; ++k)
        for (std::size_t j = 0; j < n[1]; ++j) {
            const float* from = buffer.data() + std::ptrdiff_t(j) * v.stride[1] + std::ptrdiff_t(k) * v.stride[2];
            float* to = buffer.data() + (k * n[1] + j) * n[0];
            if (from != to) std::memmove(to, from, n[0] * sizeof(float));
        }
    buffer.resize(n[0] * n[1] * n[2]);
}

// `consumed`: the caller's input (the same object as `input`), freed once nothing reads it; or null.
Volume shear_passes(const Volume& input, Volume* consumed, const Mat3& linear, const Vec3& offset, const Index3& out_size,
                    const ShearFactorization& f, fft::PlanCache& plans, int threads, BeamShearStats& st,
                    const BeamShearFilters& filters) {
    st = {};
    const Mat3 composed = composed_matrix(f);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            if (std::abs(composed[i][j] - linear[i][j]) > 1e-9 * (1.0 + std::abs(linear[i][j])))
                throw std::invalid_argument("beam shear: the factorization is not of this matrix");

    // Exact permutation: v = P w + s, so w = P^T L u + P^T (b - s).
    const Vec3 b = multiply(transpose(f.permutation.matrix()), offset - f.permutation.offset(input.size()));
    std::unique_ptr<Volume> permuted;
    if (!f.permutation.identity()) {
        permuted = std::make_unique<Volume>(permuted_copy(input, f.permutation, threads));
        if (consumed) *consumed = Volume();
    }
    const Volume& source = permuted ? *permuted : input;
    Geometry geometry = source.geometry;
    geometry.size = out_size;

    const std::vector<OffsetPass> passes = passes_with_shifts(f, b, source.size(), out_size);
    const std::vector<Grid> grids = plan_grids(passes, source.size(), out_size);
    if (passes.empty()) {  // identity after the permutation
        if (permuted) return std::move(*permuted);
        return consumed ? std::move(*consumed) : input;
    }

    // One buffer holds every intermediate and the output: the largest extent of each axis over them.
    Index3 extent{1, 1, 1};
    for (std::size_t k = 1; k < grids.size(); ++k)
        for (int a = 0; a < 3; ++a) extent[a] = std::max(extent[a], grids[k].size[a]);
    for (std::size_t k = 1; k + 1 < grids.size(); ++k) st.intermediate_sizes.push_back(grids[k].size);
    AlignedVector<float> buffer(extent[0] * extent[1] * extent[2]);  // each pass writes all it later reads
    const std::array<std::ptrdiff_t, 3> stride{1, std::ptrdiff_t(extent[0]), std::ptrdiff_t(extent[0] * extent[1])};
    st.peak_buffer_samples = buffer.size() + (permuted ? source.samples.size() : 0);

    std::array<bool, 3> resampled{};  // an axis' model holds for its first pass only
    auto model_for = [&](const OffsetPass& p) {
        const int a = p.pass.axis;
        const SpectrumModel* m = resampled[a] ? nullptr : filters.models[a];
        resampled[a] = true;
        return m;
    };
    for (std::size_t k = 1; k <= passes.size(); ++k) {
        const StridedView in = k == 1 ? contiguous_view(source) : StridedView{buffer.data(), grids[k - 1].size, stride};
        const StridedView out{buffer.data(), grids[k].size, stride};
        run_pass(in, out, passes[k - 1], grids[k - 1], grids[k], plans, threads, st, filters.sinc, model_for(passes[k - 1]));
        if (k == 1) {
            permuted.reset();
            if (consumed) *consumed = Volume();
        }
    }
    compact(buffer, {buffer.data(), out_size, stride});
    Volume out;
    out.geometry = geometry;
    out.samples = std::move(buffer);
    return out;
}

}  // namespace

Volume beam_shear_resample(const Volume& input, const Mat3& linear, const Vec3& offset, const Index3& out_size,
                           const ShearFactorization& f, fft::PlanCache& plans, int threads, BeamShearStats* stats,
                           const BeamShearFilters& filters) {
    BeamShearStats local;
    return shear_passes(input, nullptr, linear, offset, out_size, f, plans, threads, stats ? *stats : local, filters);
}

Volume beam_shear_resample(Volume&& input, const Mat3& linear, const Vec3& offset, const Index3& out_size,
                           const ShearFactorization& f, fft::PlanCache& plans, int threads, BeamShearStats* stats,
                           const BeamShearFilters& filters) {
    BeamShearStats local;
    return shear_passes(input, &input, linear, offset, out_size, f, plans, threads, stats ? *stats : local, filters);
}

}  // namespace fovea
