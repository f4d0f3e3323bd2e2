// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Frequency-domain 1-D resampling of every beam of an axis [LME], docs/methods.md 4.2:
// the trigonometric interpolant of the (boundary-extended) beam, evaluated at
// exactly the requested output positions first + j * step, for any real step
// and offset. Where the output grid is a subgrid of a periodic grid of integer
// length L = P / step, one inverse FFT of length L does it; otherwise the
// chirp-z transform (Bluestein) evaluates it with FFTs of length >= K + N.
// With the mirror boundary on a grid that is symmetric like the input's (the
// centred grid of an integer number of outputs per input extent), the even
// extension's spectrum is a DCT-II of the beam and the evaluation a DCT-III:
// half the transform lengths and real arithmetic, the same interpolant.
// Minification keeps only the components below the output's Nyquist
// frequency (anti-aliased downsampling).
#include <string>
#include <vector>

#include "libresample/axis_operator.hpp"
#include "libresample/fft_plan_cache.hpp"
#include "libresample/output_grid.hpp"

namespace fovea {

// How the beam is made periodic before the DFT:
// mirror: even extension x0..x(M-1), x(M-1)..x0 (period 2M, no jump);
// periodic: the beam itself (period M; a jump between the ends rings);
// bridge: a linear ramp of M samples from x(M-1) back to x0 (period 2M);
// window: the beam tapered (Tukey, outer 10 %) and zero-padded to 2M, the
// result divided by the same interpolation of the taper (floored at the
// taper's smallest sample value, so positions outside the data stay finite).
enum class Boundary { mirror, periodic, bridge, window };
// Frequency-domain taper against ringing, over the kept bins (k / (K + 1)).
enum class SpectralWindow { none, welch, hann, blackman };
enum class FftPath { automatic, fftw, chirpz };

Boundary parse_boundary(const std::string& name);
SpectralWindow parse_spectral_window(const std::string& name);
FftPath parse_fft_path(const std::string& name);
const char* boundary_name(Boundary b);
const char* spectral_window_name(SpectralWindow w);

struct FrequencyOptions {
    Boundary boundary = Boundary::mirror;
    SpectralWindow window = SpectralWindow::none;
    FftPath path = FftPath::automatic;
    // apply_with_offsets will be called: keep the general path (per-beam
    // offsets break the symmetry the DCT path needs).
    bool beam_offsets = false;
    // Per-bin gain in place of the window: gain[k] multiplies bin k (frequency
    // k / P cycles per input sample). It may reach past the input's Nyquist
    // (k > P / 2) up to the output's: those bins take the periodic images of the
    // input spectrum, as a spatial kernel's response does, so a filter that
    // undoes a slice profile or weighs aliasing (the spectrum-matched filter,
    // docs/methods.md 4.2) can shape them. Empty: the window over bins <= P / 2.
    std::vector<double> gain;
};

// Length of the periodic extension the engine transforms: M (periodic) or 2M.
std::size_t frequency_period(std::size_t input_size, Boundary boundary);

// [LME]: a window is unnecessary below magnification 2; Welch above.
SpectralWindow default_spectral_window(double magnification);

class FrequencyAxisResampler final : public AxisOperator {
public:
    // Plans are made here, once; `plans` should be single-threaded (threads = 1):
    // parallelism is over batches of beams. Throws std::invalid_argument when
    // path = fftw is forced but the output grid is not an FFT grid.
    FrequencyAxisResampler(const AxisMap& map, const FrequencyOptions& options, fft::PlanCache& plans);

    std::size_t input_length() const override { return map_.input_size; }
    std::size_t output_length() const override { return map_.output_size; }
    std::size_t max_batch() const override { return batch_; }
    std::unique_ptr<AxisWorkspace> make_workspace() const override;
    void apply(const BeamsIn& in, const BeamsOut& out, AxisWorkspace& ws) const override;
    // The same with beam b shifted by beam_offsets[b] samples: it is evaluated at
    // first + beam_offsets[b] + j * step (a phase ramp per beam; the per-beam
    // offsets of rotate-scaled's shear passes). Throws std::logic_error with
    // Boundary::window, whose compensation depends on the output positions.
    void apply_with_offsets(const BeamsIn& in, const BeamsOut& out, AxisWorkspace& ws, const double* beam_offsets) const;

    bool uses_chirpz() const { return chirp_length_ != 0; }
    bool uses_dct() const { return dct_length_ != 0; }
    std::size_t period() const { return period_; }
    // Transform length of the evaluation: L (FFTW path), L / 2 (DCT path) or the chirp-z length.
    std::size_t evaluation_length() const { return uses_chirpz() ? chirp_length_ : uses_dct() ? dct_length_ : grid_length_; }
    std::size_t kept_bins() const { return kept_ + 1; }

private:
    struct Workspace;
    void extend(const BeamsIn& in, float* real) const;
    void evaluate(Workspace& ws, std::size_t count, const double* beam_offsets) const;
    void run(const BeamsIn& in, const BeamsOut& out, AxisWorkspace& ws, const double* beam_offsets) const;
    void run_dct(const BeamsIn& in, const BeamsOut& out, Workspace& ws) const;
    void plan_dct(double shift, fft::PlanCache& plans);

    AxisMap map_;
    FrequencyOptions options_;
    std::size_t period_ = 0;        // P
    std::size_t kept_ = 0;          // highest kept bin K
    std::size_t grid_length_ = 0;   // L for the FFTW path
    std::size_t chirp_length_ = 0;  // FFT length for the chirp-z path (0 = FFTW path)
    std::size_t dct_length_ = 0;    // L / 2 for the DCT path (0 = not that path)
    std::vector<fft::Complex> dct_bin_factor_;  // DCT path, per bin below M: 2 exp(-i pi k / 2M) w_k / P
    std::vector<float> dct_row_gain_;           // DCT path, gain only: per bin, its gain with the image's sign
    std::vector<std::size_t> dct_image_bin_;    // DCT path, gain only, bins from M on: the bin below M it images
    std::vector<fft::Complex> dct_twiddle_;     // DCT path: exp(i pi k / 2N'), k <= N' / 2
    std::vector<std::size_t> dct_gather_;       // DCT path: input sample t -> its place in the reordered beam
    std::vector<std::size_t> dct_scatter_;      // DCT path: output sample j -> its place in the c2r output
    std::size_t batch_ = 0;
    std::vector<fft::Complex> bin_factor_;    // per kept bin: weight, window, phase of the offset, 1/P
    std::vector<std::size_t> image_bin_;      // bins past P / 2 (gain only): the input bin it images, conjugated if >= P / 2
    std::vector<float> taper_;                // boundary = window: the spatial taper
    std::vector<float> compensation_;         // boundary = window: 1 / interpolated taper per output
    std::vector<fft::Complex> chirp_out_;     // w^(j^2/2) per output sample
    fft::ComplexVector chirp_kernel_;         // DFT of w^(-m^2/2), scaled by 1/length
    const fft::Plan* forward_ = nullptr;      // r2c of the extended beams (DCT path: of the reordered beams)
    const fft::Plan* inverse_ = nullptr;      // c2r of length L (DCT path: L / 2), or c2c backward (chirp-z)
    const fft::Plan* chirp_forward_ = nullptr;
};

}  // namespace fovea
