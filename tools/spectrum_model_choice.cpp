// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/spectrum_model_choice.hpp"

#include <cmath>
#include <cstdlib>
#include <functional>
#include <utility>
#include <vector>

#include "libresample/kernels.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/message_numbers.hpp"
#include "tools/volume_io/slice_thickness.hpp"

namespace fovea {

const char* const slice_thickness_help =
    "auto: method auto's slice profile width from the header (NRRD thicknesses, DICOM SliceThickness, a NIfTI's BIDS "
    "sidecar SliceThickness), else estimated from the spectra; estimate; or MM (0 = point samples)";

namespace {

std::optional<double> thickness_option(const std::string& text) {
    if (text == "auto" || text == "estimate") return std::nullopt;
    char* end = nullptr;
    const double t = std::strtod(text.c_str(), &end);
    if (end == text.c_str() || *end != '\0' || !std::isfinite(t) || t < 0.0)
        throw UsageError("--slice-thickness: '" + text + "' is not auto, estimate or a thickness in mm >= 0");
    return t;
}

// What the model predicts for the filter and for the fixed methods a user would otherwise pick: the relative RMS
// error over all output positions (predicted_relative_mse), so a report shows how much the choice is expected to
// gain, and the real-scan benchmark can check the prediction.
nlohmann::json predicted_scores(double spacing, double step, double width, const PowerSpectrum& p, double noise) {
    constexpr double two_pi = 6.283185307179586;
    const auto kernel_response = [](const char* spec) {
        const Kernel k = parse_kernel(spec);
        return [k](double f) {
            const double r = kernel_spectrum(k, two_pi * f);
            // An interpolating B-spline divides by its sampled basis, 2/3 + cos(2 pi f) / 3.
            return k.needs_prefilter() ? r / ((2.0 + std::cos(two_pi * f)) / 3.0) : r;
        };
    };
    const std::vector<std::pair<const char*, std::function<double(double)>>> candidates = {
        {"spectrum-matched", [&](double f) { return spectrum_matched_response(f, spacing, step, width, p, noise); }},
        {"freq --window none", [](double f) { return std::abs(f) < 0.5 ? 1.0 : std::abs(f) == 0.5 ? 0.5 : 0.0; }},
        {"linear", kernel_response("linear")},
        {"cubic", kernel_response("cubic")},
        {"bspline3", kernel_response("bspline3")},
        {"lanczos", kernel_response("lanczos")},
    };
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [name, response] : candidates)
        out[name] = std::sqrt(predicted_relative_mse(response, spacing, step, width, p));
    return out;
}

// A plausible range of widths this wide (in input samples) is worth a warning: the data leave that much of the
// profile open, and a width wrong by a whole spacing costs 0.5 to 2 dB on R6 (docs/methods.md 4.2).
constexpr double uncertain_width_span = 0.5;

std::string uncertain_thickness_warning(int axis, const ProfileEstimate& e, double spacing, std::size_t length) {
    return "axis " + std::to_string(axis) + ": the slice thickness estimated from the spectra is uncertain: " +
           hundredths(e.plausible_low * spacing) + " to " + hundredths(e.plausible_high * spacing) +
           " mm fit about as well as the " + hundredths(e.width * spacing) + " mm used (" +
           std::to_string(e.bins) + " spectrum bins from " + std::to_string(length) +
           " slices; the estimate runs thin on thick slices); give --slice-thickness MM if you know it (0 for point "
           "samples)";
}

}  // namespace

SpectrumModelChoice choose_spectrum_models(const Volume& input, const std::array<std::optional<double>, 3>& steps,
                                           const std::string& thickness_text, fft::PlanCache& plans) {
    const std::optional<double> given = thickness_option(thickness_text);
    SpectrumModelChoice choice;
    nlohmann::json& report = choice.report;
    for (int a = 0; a < 3; ++a) {
        if (!steps[a]) continue;
        const double step = *steps[a];
        const std::size_t length = input.size()[a];
        nlohmann::json& r = report[std::to_string(a)];
        const double spacing = input.geometry.spacing[a];
        if (step >= 1.0) {
            r = {{"filter", "freq (anti-aliased)"}, {"why", "the axis is not magnified"}};
            continue;
        }
        // The filter also undoes the slice profile, which changes samples that stay where they were: it is for
        // slice interpolation, not for the near-unit steps of a rotation or a small rescale.
        if (step > 1.0 / 1.2) {
            r = {{"filter", "freq (sinc)"}, {"why", "magnified less than 1.2x"}};
            continue;
        }
        std::vector<int> finer;
        for (int b = 0; b < 3; ++b)
            if (b != a && input.size()[b] >= 8 && input.geometry.spacing[b] * 1.2 <= spacing) finer.push_back(b);
        if (finer.empty()) {
            r = {{"filter", "freq (sinc)"}, {"why", "no axis is 1.2x finer than this one to measure the spectrum along"}};
            continue;
        }
        if (length < 8) {
            r = {{"filter", "freq (sinc)"}, {"why", "fewer than 8 samples: too few to check the spectrum model against"}};
            continue;
        }
        const PowerSpectrum p = measure_power_spectrum(input, finer, plans);
        const AxisPeriodogram own = measure_axis_periodogram(input, a, plans);
        double width_mm = 0.0;
        std::string source;
        nlohmann::json estimate;
        std::optional<std::string> uncertain;  // warned only where the filter uses the estimate
        const std::optional<double> header = io::slice_thickness(input.metadata, a);
        if (given) {
            width_mm = *given, source = "--slice-thickness";
        } else if (header && thickness_text == "auto") {
            width_mm = *header, source = "header (NRRD thicknesses, DICOM SliceThickness or a BIDS sidecar's)";
        } else {
            const ProfileEstimate e = estimate_slice_width(own, spacing, step, p);
            width_mm = e.width * spacing, source = "estimated from the spectra";
            estimate = {{"width_samples", e.width},
                        {"candidates_samples", e.widths},
                        {"misfit", e.misfit},
                        {"bins", e.bins},
                        {"plausible_samples", {e.plausible_low, e.plausible_high}}};
            if (e.plausible_high - e.plausible_low >= uncertain_width_span)
                uncertain = uncertain_thickness_warning(a, e, spacing, length);
        }
        const double misfit = spectrum_misfit(own, spacing, step, width_mm / spacing, p);
        // What every outcome past here reports; the checks and the filter add to it.
        r = {{"slice_thickness_mm", width_mm}, {"slice_thickness_source", source}, {"misfit", misfit}};
        if (!estimate.is_null()) r["slice_thickness_estimate"] = estimate;
        if (!(misfit <= spectrum_model_misfit_limit)) {
            r["filter"] = "freq (sinc)";
            r["why"] = "the spectrum measured along axes " + nlohmann::json(p.axes).dump() +
                       " does not describe this axis (misfit " + two_digits(misfit) + ", limit " +
                       two_digits(spectrum_model_misfit_limit) + ")";
            continue;
        }
        const double noise = 0.1 * p.noise_floor;
        const double low_band = spectrum_matched_low_band_minimum(spacing, step, width_mm / spacing, p, noise);
        r["low_band_minimum"] = low_band;
        if (!(low_band >= spectrum_matched_low_band_limit)) {
            r["filter"] = "freq (sinc)";
            r["why"] = "the filter would keep only " + two_digits(low_band) +
                       " of the signal below half the Nyquist frequency (limit " +
                       two_digits(spectrum_matched_low_band_limit) + "): the measured spectrum has gaps the object's does not";
            continue;
        }
        choice.models[a] = SpectrumModel{p, spacing, width_mm / spacing, noise};
        if (uncertain) choice.warnings.push_back(*uncertain);
        nlohmann::json response = nlohmann::json::object();
        for (double frac : {0.25, 0.5, 0.75, 1.0, 1.25, 1.5})
            response[two_digits(frac)] =
                spectrum_matched_response(0.5 * frac, spacing, step, width_mm / spacing, p, noise);
        r["predicted_relative_rms"] = predicted_scores(spacing, step, width_mm / spacing, p, noise);
        r["filter"] = "spectrum-matched";
        r["spectrum_axes"] = p.axes;
        r["spectrum_beams"] = p.beams;
        r["noise"] = noise;
        r["response_at_input_nyquist_fraction"] = response;
    }
    return choice;
}

}  // namespace fovea
