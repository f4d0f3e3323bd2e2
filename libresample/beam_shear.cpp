// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/beam_shear.hpp"

#include <algorithm>
#include <cmath>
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

// Every beam along `axis` of `in` resampled into `out` by op, beam b shifted by offset_of(b's other coordinates).
void apply_sheared(const Volume& in, Volume& out, int axis, const FrequencyAxisResampler& op, const Vec3& shear,
                   int threads) {
    const Index3& n = in.size();
    const Index3& no = out.size();
    std::size_t inner = 1, outer = 1;
    for (int a = 0; a < axis; ++a) inner *= n[a];
    for (int a = axis + 1; a < 3; ++a) outer *= n[a];
    const std::size_t m = n[axis], mo = no[axis];
    const std::size_t batch = std::max<std::size_t>(1, op.max_batch());
    const bool rows = inner == 1;
    const std::size_t beams_per_block = rows ? outer : inner;
    const std::size_t batches = (beams_per_block + batch - 1) / batch;
    const std::size_t items = rows ? batches : outer * batches;
    // Beam coordinates: (inner index, outer index) -> the two other axes.
    const int first_other = axis == 0 ? 1 : 0, second_other = axis == 2 ? 1 : 2;

    std::vector<std::unique_ptr<AxisWorkspace>> workspaces(worker_count(items, threads));
    for (auto& ws : workspaces) ws = op.make_workspace();
    std::vector<std::vector<double>> offsets(workspaces.size(), std::vector<double>(batch));

    parallel_for_worker(items, threads, [&](std::size_t item, std::size_t worker) {
        const std::size_t block = rows ? 0 : item / batches;
        const std::size_t first = (rows ? item : item % batches) * batch;
        const std::size_t count = std::min(batch, beams_per_block - first);
        std::vector<double>& off = offsets[worker];
        for (std::size_t b = 0; b < count; ++b) {
            std::size_t c1, c2;  // coordinates along first_other, second_other
            if (rows) {
                c1 = (first + b) % n[1];
                c2 = (first + b) / n[1];
            } else if (axis == 1) {
                c1 = first + b;  // x
                c2 = block;      // z
            } else {
                c1 = (first + b) % n[0];
                c2 = (first + b) / n[0];
            }
            off[b] = shear[first_other] * double(c1) + shear[second_other] * double(c2);
        }
        if (rows) {
            BeamsIn src{in.samples.data() + first * m, 1, std::ptrdiff_t(m), count};
            BeamsOut dst{out.samples.data() + first * mo, 1, std::ptrdiff_t(mo), count};
            op.apply_with_offsets(src, dst, *workspaces[worker], off.data());
        } else {
            BeamsIn src{in.samples.data() + block * m * inner + first, std::ptrdiff_t(inner), 1, count};
            BeamsOut dst{out.samples.data() + block * mo * inner + first, std::ptrdiff_t(inner), 1, count};
            op.apply_with_offsets(src, dst, *workspaces[worker], off.data());
        }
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

// One pass: every beam along the pass axis of `in` (grid gi) into a new volume of grid go.
Volume run_pass(const Volume& in, const OffsetPass& p, const Grid& gi, const Grid& go, fft::PlanCache& plans, int threads,
                BeamShearStats& st, bool count_input, bool sinc, const SpectrumModel* model) {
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
    Geometry g = in.geometry;
    g.size = go.size;
    Volume out(g);
    // Live now: the pass's source (unless it is the caller's input) and its result.
    st.peak_buffer_samples = std::max(st.peak_buffer_samples, (count_input ? in.samples.size() : 0) + out.samples.size());
    apply_sheared(in, out, a, op, shear, threads);
    return out;
}

}  // namespace

Volume beam_shear_resample(const Volume& input, const Mat3& linear, const Vec3& offset, const Index3& out_size,
                           const ShearFactorization& f, fft::PlanCache& plans, int threads, BeamShearStats* stats,
                           const BeamShearFilters& filters) {
    BeamShearStats local;
    BeamShearStats& st = stats ? *stats : local;
    st = {};
    const Mat3 composed = composed_matrix(f);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            if (std::abs(composed[i][j] - linear[i][j]) > 1e-9 * (1.0 + std::abs(linear[i][j])))
                throw std::invalid_argument("beam shear: the factorization is not of this matrix");

    // Exact permutation: v = P w + s, so w = P^T L u + P^T (b - s).
    const Vec3 b = multiply(transpose(f.permutation.matrix()), offset - f.permutation.offset(input.size()));
    std::unique_ptr<Volume> permuted;
    if (!f.permutation.identity()) permuted = std::make_unique<Volume>(permuted_copy(input, f.permutation, threads));
    const Volume& source = permuted ? *permuted : input;

    const std::vector<OffsetPass> passes = passes_with_shifts(f, b, source.size(), out_size);
    const std::vector<Grid> grids = plan_grids(passes, source.size(), out_size);
    if (passes.empty()) return permuted ? std::move(*permuted) : input;  // identity after the permutation

    std::array<bool, 3> resampled{};  // an axis' model holds for its first pass only
    auto model_for = [&](const OffsetPass& p) {
        const int a = p.pass.axis;
        const SpectrumModel* m = resampled[a] ? nullptr : filters.models[a];
        resampled[a] = true;
        return m;
    };
    Volume current = run_pass(source, passes[0], grids[0], grids[1], plans, threads, st, bool(permuted), filters.sinc,
                              model_for(passes[0]));
    permuted.reset();
    for (std::size_t k = 2; k <= passes.size(); ++k) {
        st.intermediate_sizes.push_back(grids[k - 1].size);
        current = run_pass(current, passes[k - 1], grids[k - 1], grids[k], plans, threads, st, true, filters.sinc,
                           model_for(passes[k - 1]));
    }
    return current;
}

}  // namespace fovea
