// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Affine resampling in index space by 1-D scaled beam shears, each done
// exactly in the frequency domain (docs/methods.md 4.2, 4.3; [LME]).
//
// out(u) = in(L u + b) for the output index u in [0, out_size). The linear
// part is factored by factor_shears (shear_factorization.hpp): an exact
// signed permutation (an index copy), then passes Q1..QK. Pass k resamples
// every beam along its axis a of intermediate k-1 into intermediate k: beam
// sample j (intermediate index w) reads the beam's trigonometric interpolant
// at w'_a = row . w + c_k, i.e. a scaled shift per beam: one DFT of the
// mirror-extended beam (period 2M, so nothing wraps around: the far end of a
// beam never folds onto the near end), a phase ramp for the beam's own offset
// (row . w over the beam's other coordinates), and the evaluation at the
// scaled positions by one inverse FFT where the step makes them an FFT grid,
// else by the chirp-z transform (FrequencyAxisResampler).
//
// Intermediate grids: intermediate k keeps the index coordinates of the
// previous one except along the pass axis. An axis takes the output's range
// at its last pass and the input's before its first; between (the axis a of
// the order a,b,c,a) its range is the bounding box of the sheared input
// support (the input box [-0.5, n-0.5] pushed through the passes), clipped to
// what later passes read, plus a margin of 2 samples. So buffers hold the
// sheared data and no more. Translations are put into the pass offsets c_k
// (an axis keeps the input's offset until its first pass and has none after).
// Samples whose input position lies outside the data carry the interpolant's
// mirror continuation; the caller overwrites them with the fill value.
#include <array>
#include <vector>

#include "libresample/fft_plan_cache.hpp"
#include "libresample/shear_factorization.hpp"
#include "libresample/spectrum_matched.hpp"
#include "libresample/volume.hpp"

namespace fovea {

// How the passes weigh their bins: freq's window default per pass (Welch from magnification 2), or with `sinc`
// none, and on the first pass along a source (permuted) axis that has a model and magnifies, the spectrum-matched
// gain (--method auto, docs/methods.md 4.2). Later passes along an axis read resampled data: no model there.
struct BeamShearFilters {
    bool sinc = false;
    std::array<const SpectrumModel*, 3> models{};
};

struct BeamShearStats {
    std::vector<Index3> intermediate_sizes;  // after the permutation, after each pass but the last
    std::vector<std::string> evaluation;     // per pass: "fftw" or "chirpz"
    std::vector<std::string> filter;         // per pass: the window's name or "spectrum-matched"
    std::size_t peak_buffer_samples = 0;     // live buffers besides the input: the shared one (and a permuted copy)
};

// Samples only: the result has out_size and the input's spacing; the caller
// sets the geometry. plans: single-threaded (threads = 1); `threads` workers
// run batches of beams. The intermediates and the output share one buffer of
// their largest extents (each pass after the first runs in place), so the
// memory is the input and that buffer; given as an rvalue, the input is freed
// once the first pass (or the permutation) has read it.
Volume beam_shear_resample(const Volume& input, const Mat3& linear, const Vec3& offset, const Index3& out_size,
                           const ShearFactorization& factorization, fft::PlanCache& plans, int threads,
                           BeamShearStats* stats = nullptr, const BeamShearFilters& filters = {});
Volume beam_shear_resample(Volume&& input, const Mat3& linear, const Vec3& offset, const Index3& out_size,
                           const ShearFactorization& factorization, fft::PlanCache& plans, int threads,
                           BeamShearStats* stats = nullptr, const BeamShearFilters& filters = {});

}  // namespace fovea
