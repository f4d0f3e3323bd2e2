// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/frequency_axis.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace fovea {
namespace {

using fft::Complex;

constexpr double pi = 3.14159265358979323846;

// exp(i pi alpha k^2 / P) with the angle reduced in double before it grows.
std::complex<double> chirp(double alpha_over_p, double k) {
    const double turns = std::fmod(0.5 * alpha_over_p * k * k, 1.0);
    return std::polar(1.0, 2.0 * pi * turns);
}

double window_weight(SpectralWindow w, double k, double edge) {
    const double x = k / edge;
    switch (w) {
        case SpectralWindow::none: return 1.0;
        case SpectralWindow::welch: return 1.0 - x * x;
        case SpectralWindow::hann: return 0.5 * (1.0 + std::cos(pi * x));
        case SpectralWindow::blackman: return 0.42 + 0.5 * std::cos(pi * x) + 0.08 * std::cos(2.0 * pi * x);
    }
    return 1.0;
}

// Tukey taper over the outer 10 % of the beam; it never reaches 0 on a sample,
// so the reciprocal compensation stays finite.
std::vector<float> tukey_taper(std::size_t m) {
    const std::size_t t_width = std::max<std::size_t>(1, std::size_t(std::lround(0.1 * double(m))));
    std::vector<float> w(m, 1.0f);
    for (std::size_t t = 0; t < std::min(t_width, m); ++t) {
        const float v = float(0.5 * (1.0 - std::cos(pi * (double(t) + 0.5) / double(t_width))));
        w[t] = std::min(w[t], v);
        w[m - 1 - t] = std::min(w[m - 1 - t], v);
    }
    return w;
}

fft::Layout batched(std::size_t length, std::size_t batch, std::size_t in_distance, std::size_t out_distance) {
    return {{{std::ptrdiff_t(length), 1, 1}}, {{std::ptrdiff_t(batch), std::ptrdiff_t(in_distance), std::ptrdiff_t(out_distance)}}};
}

// `batch` transforms of `length` with sample t of transform b at t * batch + b (both sides).
fft::Layout interleaved(std::size_t length, std::size_t batch) {
    return {{{std::ptrdiff_t(length), std::ptrdiff_t(batch), std::ptrdiff_t(batch)}}, {{std::ptrdiff_t(batch), 1, 1}}};
}

}  // namespace

Boundary parse_boundary(const std::string& name) {
    if (name == "mirror") return Boundary::mirror;
    if (name == "periodic") return Boundary::periodic;
    if (name == "bridge") return Boundary::bridge;
    if (name == "window") return Boundary::window;
    throw std::invalid_argument("unknown boundary '" + name + "' (mirror, periodic, bridge, window)");
}

SpectralWindow parse_spectral_window(const std::string& name) {
    if (name == "none") return SpectralWindow::none;
    if (name == "welch") return SpectralWindow::welch;
    if (name == "hann") return SpectralWindow::hann;
    if (name == "blackman") return SpectralWindow::blackman;
    throw std::invalid_argument("unknown window '" + name + "' (none, welch, hann, blackman)");
}

FftPath parse_fft_path(const std::string& name) {
    if (name == "auto") return FftPath::automatic;
    if (name == "fftw") return FftPath::fftw;
    if (name == "chirpz") return FftPath::chirpz;
    throw std::invalid_argument("unknown fft path '" + name + "' (auto, fftw, chirpz)");
}

const char* boundary_name(Boundary b) {
    switch (b) {
        case Boundary::mirror: return "mirror";
        case Boundary::periodic: return "periodic";
        case Boundary::bridge: return "bridge";
        case Boundary::window: return "window";
    }
    return "?";
}

const char* spectral_window_name(SpectralWindow w) {
    switch (w) {
        case SpectralWindow::none: return "none";
        case SpectralWindow::welch: return "welch";
        case SpectralWindow::hann: return "hann";
        case SpectralWindow::blackman: return "blackman";
    }
    return "?";
}

std::size_t frequency_period(std::size_t input_size, Boundary boundary) {
    return boundary == Boundary::periodic ? input_size : 2 * input_size;
}

SpectralWindow default_spectral_window(double magnification) {
    return magnification >= 2.0 ? SpectralWindow::welch : SpectralWindow::none;
}

struct FrequencyAxisResampler::Workspace final : AxisWorkspace {
    AlignedVector<float> real;         // extended beams [t][b]
    fft::ComplexVector spectrum;       // r2c output [k][b]
    fft::ComplexVector evaluation;     // c2r input or chirp-z buffer [k][b]
    AlignedVector<float> evaluated;    // c2r output [j][b]
    AlignedVector<float> dct_bins;     // DCT path: weighted DCT-II bins [k][b], k <= N'
};

namespace {

// Beam b's samples into real[b * length + t]. Interleaved columns (adjacent
// beams, the y and z axes) are read row by row, contiguously.
void gather_beams(const BeamsIn& in, std::size_t m, float* real, std::size_t length) {
    if (in.beam_stride == 1 && in.count > 1) {
        for (std::size_t t = 0; t < m; ++t) {
            const float* row = in.data + std::ptrdiff_t(t) * in.sample_stride;
            for (std::size_t b = 0; b < in.count; ++b) real[b * length + t] = row[b];
        }
        return;
    }
    for (std::size_t b = 0; b < in.count; ++b) {
        const float* src = in.data + std::ptrdiff_t(b) * in.beam_stride;
        float* beam = real + b * length;
        for (std::size_t t = 0; t < m; ++t) beam[t] = src[std::ptrdiff_t(t) * in.sample_stride];
    }
}

}  // namespace

FrequencyAxisResampler::FrequencyAxisResampler(const AxisMap& map, const FrequencyOptions& options, fft::PlanCache& plans)
    : map_(map), options_(options) {
    const std::size_t m = map.input_size, n = map.output_size;
    const double alpha = map.step, t0 = map.first;
    if (m == 0 || n == 0 || !(alpha > 0.0)) throw std::invalid_argument("frequency resampling: empty axis or step <= 0");
    period_ = frequency_period(m, options.boundary);
    const double p = double(period_);

    // Bins up to the input's Nyquist, and below the output's (anti-aliasing) when minifying.
    const double output_nyquist_bin = p / (2.0 * alpha);
    const std::size_t output_nyquist = std::size_t(std::floor(output_nyquist_bin + 1e-9));
    kept_ = options.gain.empty() ? std::min(period_ / 2, output_nyquist) : std::min(options.gain.size() - 1, output_nyquist);

    const double l_exact = p / alpha;
    const double l_round = std::round(l_exact);
    const bool fft_grid = l_round >= 1.0 && std::abs(l_exact - l_round) <= 1e-9 * std::max(1.0, l_exact);
    bool use_chirpz = options.path == FftPath::chirpz || (options.path == FftPath::automatic && !fft_grid);
    if (options.path == FftPath::fftw && !fft_grid)
        throw std::invalid_argument("--fft fftw: the output grid (step " + std::to_string(alpha) + " samples, period " +
                                    std::to_string(period_) + ") is not an FFT grid; use chirpz or auto");
    if (use_chirpz) chirp_length_ = fft::fast_length(kept_ + n);
    else grid_length_ = std::size_t(l_round);

    if (options.boundary == Boundary::mirror && !options.beam_offsets && !use_chirpz && grid_length_ % 2 == 0) {
        const double shift = (t0 + 0.5) / alpha - 0.5;
        if (std::abs(shift - std::round(shift)) <= 1e-9 * std::max(1.0, std::abs(shift))) {
            plan_dct(shift, plans);
            return;
        }
    }

    const std::size_t longest = std::max({period_, evaluation_length(), n});
    batch_ = std::clamp<std::size_t>((std::size_t(1) << 17) / longest, 8, 256);

    bin_factor_.resize(kept_ + 1);
    const double edge = double(kept_) + 1.0;
    for (std::size_t k = 0; k <= kept_; ++k) {
        double weight;
        if (!options.gain.empty()) {
            weight = options.gain[k] / p;  // bins past P/2 are images, not the other half of the Nyquist bin
        } else {
            // The real interpolant splits an even period's Nyquist bin between +-P/2.
            weight = (period_ % 2 == 0 && k == period_ / 2) ? 0.5 : 1.0;
            weight *= window_weight(options.window, double(k), edge) / p;
        }
        std::complex<double> f = std::polar(weight, 2.0 * pi * double(k) * t0 / p);
        if (use_chirpz) {
            f *= chirp(alpha / p, double(k));
            if (k == 0) f *= 0.5;  // y = 2 Re(z) counts bin 0 twice
        } else if (grid_length_ % 2 == 0 && k == grid_length_ / 2) {
            f *= 2.0;  // c2r counts its Nyquist bin once; the interpolant has it at +-k
        }
        bin_factor_[k] = Complex(f);
    }
    if (kept_ > period_ / 2) {
        image_bin_.resize(kept_ + 1);
        for (std::size_t k = 0; k <= kept_; ++k) image_bin_[k] = k % period_;
    }

    forward_ = &plans.r2c(batched(period_, batch_, period_, period_ / 2 + 1));
    if (use_chirpz) {
        const std::size_t l2 = chirp_length_;
        chirp_forward_ = &plans.c2c(batched(l2, batch_, l2, l2), fft::Sign::forward, true);
        inverse_ = &plans.c2c(batched(l2, batch_, l2, l2), fft::Sign::backward, true);
        // Kernel w^(-m^2/2) for m in [-K, N-1], circularly placed, transformed once per axis.
        chirp_kernel_.assign(l2, Complex(0.0f));
        for (std::ptrdiff_t mm = -std::ptrdiff_t(kept_); mm < std::ptrdiff_t(n); ++mm)
            chirp_kernel_[std::size_t((mm + std::ptrdiff_t(l2)) % std::ptrdiff_t(l2))] =
                Complex(std::conj(chirp(alpha / p, double(mm))));
        const fft::Plan& kernel_plan = plans.c2c({{{std::ptrdiff_t(l2), 1, 1}}, {}}, fft::Sign::forward, true);
        kernel_plan.execute(chirp_kernel_.data(), chirp_kernel_.data());
        for (auto& v : chirp_kernel_) v /= float(l2);
        chirp_out_.resize(n);
        for (std::size_t j = 0; j < n; ++j) chirp_out_[j] = Complex(chirp(alpha / p, double(j)));
    } else {
        inverse_ = &plans.c2r(batched(grid_length_, batch_, grid_length_ / 2 + 1, grid_length_));
    }

    if (options.boundary == Boundary::window) {
        taper_ = tukey_taper(m);
        // The same interpolation of the taper alone gives the compensation.
        std::vector<float> ones(m, 1.0f), interpolated(n);
        auto ws = make_workspace();
        apply({ones.data(), 1, std::ptrdiff_t(m), 1}, {interpolated.data(), 1, std::ptrdiff_t(n), 1}, *ws);
        const float floor = *std::min_element(taper_.begin(), taper_.end());
        compensation_.resize(n);
        for (std::size_t j = 0; j < n; ++j) compensation_[j] = 1.0f / std::max(interpolated[j], floor);
    }
}

// The even extension x_e of period P = 2M has DFT X_k = exp(i pi k / P) C_k,
// C = DCT-II(x); its real interpolant at position s is
//   (1/P) [C_0 + 2 sum_k w_k C_k cos(pi k (s + 1/2) / M)].
// At s_j = first + j step with s_j + 1/2 = (j + shift + 1/2) step and
// M / step = L / 2 = N', that is (1/P) DCT-III_N'(w C)[j + shift]. Bin M (the
// mirror's Nyquist: C_M = 0) and bin N' (the output's: cos = 0 at every output)
// add nothing, so the bins are those of the general path below both.
// Both DCTs run as FFTs of their own length (Makhoul 1980): DCT-II(x)_k =
// 2 Re(exp(-i pi k / 2M) V_k) with V the DFT of x reordered (even samples
// ascending, odd ones descending), and DCT-III(D) reordered back is the c2r of
// (D_k - i D_(N'-k)) exp(i pi k / 2N'). The reorderings are folded into the
// gather and the scatter. FFTW's own REDFT10/01 measured slower than this here
// (R5's z axis, one thread: 0.15 s against 0.13 s for the whole pass, on a busy machine).
void FrequencyAxisResampler::plan_dct(double shift, fft::PlanCache& plans) {
    const std::size_t m = map_.input_size, n = map_.output_size;
    dct_length_ = grid_length_ / 2;
    grid_length_ = 0;
    const std::size_t l = dct_length_;
    // Interleaved batches of ~32 KiB per buffer (measured on R5's z axis: 32 beams of 240 run
    // 2x faster than 256, whose buffers spill out of L1 at every butterfly stage).
    batch_ = std::clamp<std::size_t>((std::size_t(1) << 13) / std::max({m, l, n}) / 8 * 8, 8, 64);
    const bool gain = !options_.gain.empty();
    const std::size_t top = gain ? std::min(kept_, l - 1) : std::min({kept_, m - 1, l - 1});
    const double edge = double(kept_) + 1.0;
    dct_bin_factor_.resize(std::min(top, m - 1) + 1);
    for (std::size_t k = 0; k < dct_bin_factor_.size(); ++k) {
        const double w = gain ? 1.0 : window_weight(options_.window, double(k), edge);
        dct_bin_factor_[k] = Complex(std::polar(2.0 * w / double(period_), -pi * double(k) / (2.0 * double(m))));
    }
    if (gain) {
        // C_(k + 2M) = -C_k and C_(2M - k) = -C_k: bin k images bin r = k mod 2M (r < M),
        // or 2M - r with the other sign (r > M); C_M = 0.
        dct_row_gain_.resize(top + 1);
        dct_image_bin_.assign(top + 1 > m ? top + 1 - m : 0, 0);
        for (std::size_t k = 0; k <= top; ++k) {
            const std::size_t r = k % (2 * m);
            const double sign = (k / (2 * m)) % 2 == 0 ? 1.0 : -1.0;
            double g = options_.gain[k] * (r < m ? sign : r == m ? 0.0 : -sign);
            if (k >= m) dct_image_bin_[k - m] = r < m ? r : r == m ? 0 : 2 * m - r;
            dct_row_gain_[k] = float(g);
        }
    }
    dct_twiddle_.resize(l / 2 + 1);
    for (std::size_t k = 0; k <= l / 2; ++k) dct_twiddle_[k] = Complex(std::polar(1.0, pi * double(k) / (2.0 * double(l))));
    dct_gather_.resize(m);
    for (std::size_t t = 0; t < m; ++t) dct_gather_[t] = t % 2 == 0 ? t / 2 : m - 1 - (t - 1) / 2;
    const std::ptrdiff_t period = 2 * std::ptrdiff_t(l), offset = std::llround(shift);
    dct_scatter_.resize(n);
    for (std::size_t j = 0; j < n; ++j) {
        std::ptrdiff_t r = ((std::ptrdiff_t(j) + offset) % period + period) % period;
        if (r >= std::ptrdiff_t(l)) r = period - 1 - r;  // DCT-III output is even about -1/2 and N' - 1/2
        const std::size_t u = std::size_t(r);
        dct_scatter_[j] = u % 2 == 0 ? u / 2 : l - 1 - (u - 1) / 2;
    }
    // Interleaved beams ([sample][beam]): the gather and scatter of y and z beams
    // become row copies, and the per-bin loops run over beams with one factor.
    forward_ = &plans.r2c(interleaved(m, batch_));
    inverse_ = &plans.c2r(interleaved(l, batch_));
}

std::unique_ptr<AxisWorkspace> FrequencyAxisResampler::make_workspace() const {
    auto ws = std::make_unique<Workspace>();
    if (uses_dct()) {
        const std::size_t m = map_.input_size, l = dct_length_;
        ws->real.assign(m * batch_, 0.0f);
        ws->spectrum.assign((m / 2 + 1) * batch_, Complex(0.0f));
        ws->dct_bins.assign((l + 1) * batch_, 0.0f);  // rows from the top kept bin on stay 0
        ws->evaluation.assign((l / 2 + 1) * batch_, Complex(0.0f));
        ws->evaluated.assign(l * batch_, 0.0f);
        return ws;
    }
    ws->real.assign(period_ * batch_, 0.0f);
    ws->spectrum.assign((period_ / 2 + 1) * batch_, Complex(0.0f));
    if (uses_chirpz()) {
        ws->evaluation.assign(chirp_length_ * batch_, Complex(0.0f));
    } else {
        ws->evaluation.assign((grid_length_ / 2 + 1) * batch_, Complex(0.0f));
        ws->evaluated.assign(grid_length_ * batch_, 0.0f);
    }
    return ws;
}

void FrequencyAxisResampler::extend(const BeamsIn& in, float* real) const {
    const std::size_t m = map_.input_size, p = period_;
    gather_beams(in, m, real, p);
    for (std::size_t b = 0; b < in.count; ++b) {
        float* beam = real + b * p;
        if (!taper_.empty())
            for (std::size_t t = 0; t < m; ++t) beam[t] *= taper_[t];
        float* ext = beam + m;
        switch (options_.boundary) {
            case Boundary::periodic: break;
            case Boundary::mirror:
                for (std::size_t t = 0; t < m; ++t) ext[t] = beam[m - 1 - t];
                break;
            case Boundary::bridge:
                for (std::size_t u = 0; u < m; ++u)
                    ext[u] = beam[m - 1] + (beam[0] - beam[m - 1]) * float(double(u + 1) / double(m + 1));
                break;
            case Boundary::window: std::fill(ext, ext + m, 0.0f); break;
        }
    }
}

void FrequencyAxisResampler::evaluate(Workspace& ws, std::size_t count, const double* beam_offsets) const {
    const std::size_t spectrum_length = period_ / 2 + 1;
    const std::size_t evaluation_stride = uses_chirpz() ? chirp_length_ : grid_length_ / 2 + 1;
    const std::size_t half = period_ / 2;
    // Bin k's input value: the spectrum up to P/2, its periodic (conjugate) images past it.
    auto input_bin = [&](const Complex* src, std::size_t k) {
        if (k <= half) return src[k];
        const std::size_t r = image_bin_[k];
        return r <= half ? src[r] : std::conj(src[period_ - r]);
    };
    for (std::size_t b = 0; b < count; ++b) {
        const Complex* src = ws.spectrum.data() + b * spectrum_length;
        Complex* dst = ws.evaluation.data() + b * evaluation_stride;
        if (beam_offsets && beam_offsets[b] != 0.0) {
            // exp(2 pi i k offset / P) by recurrence in double (error ~ k eps, far below float).
            // Spelled out: std::complex's operator* guards against inf/nan through a library call per bin.
            const std::complex<double> ramp = std::polar(1.0, 2.0 * pi * std::fmod(beam_offsets[b], double(period_)) / double(period_));
            const double rr = ramp.real(), ri = ramp.imag();
            double pr = 1.0, pi_ = 0.0;
            for (std::size_t k = 0; k <= kept_; ++k) {
                const float cr = float(pr), ci = float(pi_);
                const float br = bin_factor_[k].real(), bi = bin_factor_[k].imag();
                const float fr = br * cr - bi * ci, fi = br * ci + bi * cr;
                const Complex x = input_bin(src, k);
                const float sr = x.real(), si = x.imag();
                dst[k] = Complex(sr * fr - si * fi, sr * fi + si * fr);
                const double next = pr * rr - pi_ * ri;
                pi_ = pr * ri + pi_ * rr;
                pr = next;
            }
        } else {
            const std::size_t direct = std::min(kept_, half);
            for (std::size_t k = 0; k <= direct; ++k) dst[k] = src[k] * bin_factor_[k];
            for (std::size_t k = direct + 1; k <= kept_; ++k) dst[k] = input_bin(src, k) * bin_factor_[k];
        }
        std::fill(dst + kept_ + 1, dst + evaluation_stride, Complex(0.0f));
    }
    if (!uses_chirpz()) {
        inverse_->execute(ws.evaluation.data(), ws.evaluated.data());
        return;
    }
    chirp_forward_->execute(ws.evaluation.data(), ws.evaluation.data());
    for (std::size_t b = 0; b < count; ++b) {
        Complex* beam = ws.evaluation.data() + b * chirp_length_;
        for (std::size_t r = 0; r < chirp_length_; ++r) beam[r] *= chirp_kernel_[r];
    }
    inverse_->execute(ws.evaluation.data(), ws.evaluation.data());
}

void FrequencyAxisResampler::apply(const BeamsIn& in, const BeamsOut& out, AxisWorkspace& base) const {
    run(in, out, base, nullptr);
}

void FrequencyAxisResampler::apply_with_offsets(const BeamsIn& in, const BeamsOut& out, AxisWorkspace& base,
                                                const double* beam_offsets) const {
    if (options_.boundary == Boundary::window)
        throw std::logic_error("frequency resampling: per-beam offsets do not work with the window boundary");
    run(in, out, base, beam_offsets);
}

void FrequencyAxisResampler::run_dct(const BeamsIn& in, const BeamsOut& out, Workspace& ws) const {
    const std::size_t m = map_.input_size, n = map_.output_size, l = dct_length_, top = dct_bin_factor_.size();
    const std::size_t rows = dct_row_gain_.empty() ? top : dct_row_gain_.size();
    const std::size_t half_m = m / 2 + 1, half_l = l / 2 + 1, batch = batch_, count = in.count;
    float* real = ws.real.data();
    if (in.beam_stride == 1) {
        for (std::size_t t = 0; t < m; ++t)
            std::copy_n(in.data + std::ptrdiff_t(t) * in.sample_stride, count, real + dct_gather_[t] * batch);
    } else {
        for (std::size_t b = 0; b < count; ++b) {
            const float* src = in.data + std::ptrdiff_t(b) * in.beam_stride;
            for (std::size_t t = 0; t < m; ++t) real[dct_gather_[t] * batch + b] = src[std::ptrdiff_t(t) * in.sample_stride];
        }
    }
    forward_->execute(real, ws.spectrum.data());

    // d_k = w_k C_k / P = Re(factor_k V_k), V_k = conj(V_(M-k)) above M / 2.
    const float* v = reinterpret_cast<const float*>(ws.spectrum.data());
    float* d = ws.dct_bins.data();
    for (std::size_t k = 0; k < top; ++k) {
        const bool mirrored = k >= half_m;
        const float fr = dct_bin_factor_[k].real(), fi = mirrored ? -dct_bin_factor_[k].imag() : dct_bin_factor_[k].imag();
        const float* row = v + 2 * (mirrored ? m - k : k) * batch;
        float* dk = d + k * batch;
        for (std::size_t b = 0; b < batch; ++b) dk[b] = fr * row[2 * b] - fi * row[2 * b + 1];
    }
    // Gains (and images past M): from the top down, so images read bins below M before those are scaled.
    for (std::size_t k = dct_row_gain_.empty() ? 0 : rows; k-- > 0;) {
        const float g = dct_row_gain_[k];
        float* dk = d + k * batch;
        const float* src = k < m ? dk : d + dct_image_bin_[k - m] * batch;
        for (std::size_t b = 0; b < batch; ++b) dk[b] = g * src[b];
    }
    // c2r input (d_k - i d_(N'-k)) exp(i pi k / 2N').
    float* e = reinterpret_cast<float*>(ws.evaluation.data());
    for (std::size_t k = 0; k < half_l; ++k) {
        const float tr = dct_twiddle_[k].real(), ti = dct_twiddle_[k].imag();
        const float* re = d + k * batch;
        const float* im = d + (l - k) * batch;
        float* ek = e + 2 * k * batch;
        for (std::size_t b = 0; b < batch; ++b) {
            ek[2 * b] = re[b] * tr + im[b] * ti;
            ek[2 * b + 1] = re[b] * ti - im[b] * tr;
        }
    }
    inverse_->execute(ws.evaluation.data(), ws.evaluated.data());

    const float* y = ws.evaluated.data();
    if (out.beam_stride == 1) {
        for (std::size_t j = 0; j < n; ++j)
            std::copy_n(y + dct_scatter_[j] * batch, out.count, out.data + std::ptrdiff_t(j) * out.sample_stride);
        return;
    }
    for (std::size_t b = 0; b < out.count; ++b) {
        float* dst = out.data + std::ptrdiff_t(b) * out.beam_stride;
        for (std::size_t j = 0; j < n; ++j) dst[std::ptrdiff_t(j) * out.sample_stride] = y[dct_scatter_[j] * batch + b];
    }
}

void FrequencyAxisResampler::run(const BeamsIn& in, const BeamsOut& out, AxisWorkspace& base, const double* beam_offsets) const {
    auto& ws = static_cast<Workspace&>(base);
    if (uses_dct()) {
        if (beam_offsets) throw std::logic_error("frequency resampling: per-beam offsets need FrequencyOptions::beam_offsets");
        run_dct(in, out, ws);
        return;
    }
    const std::size_t n = map_.output_size;
    extend(in, ws.real.data());
    forward_->execute(ws.real.data(), ws.spectrum.data());
    evaluate(ws, in.count, beam_offsets);
    for (std::size_t b = 0; b < out.count; ++b) {
        float* dst = out.data + std::ptrdiff_t(b) * out.beam_stride;
        if (uses_chirpz()) {
            const Complex* beam = ws.evaluation.data() + b * chirp_length_;
            for (std::size_t j = 0; j < n; ++j) {
                const Complex w = chirp_out_[j];
                float v = 2.0f * (w.real() * beam[j].real() - w.imag() * beam[j].imag());
                if (!compensation_.empty()) v *= compensation_[j];
                dst[std::ptrdiff_t(j) * out.sample_stride] = v;
            }
        } else {
            const float* beam = ws.evaluated.data() + b * grid_length_;
            for (std::size_t j = 0; j < n; ++j) {
                float v = beam[j % grid_length_];
                if (!compensation_.empty()) v *= compensation_[j];
                dst[std::ptrdiff_t(j) * out.sample_stride] = v;
            }
        }
    }
}

}  // namespace fovea
