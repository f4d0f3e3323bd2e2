// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// --method auto of resample-iso and rotate-scaled (docs/methods.md 4.2): per magnified input axis, the spectrum
// model of the spectrum-matched filter (the power spectrum along the axes at least 1.2x finer, the slice profile
// from the option, the header or an estimate, the noise floor), checked against the axis itself; or the reason
// the axis gets the sinc interpolator instead. The report says which, per axis.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libresample/fft_plan_cache.hpp"
#include "libresample/spectrum_matched.hpp"
#include "libresample/volume.hpp"

namespace fovea {

struct SpectrumModelChoice {
    std::array<std::optional<SpectrumModel>, 3> models;  // by input axis; empty = sinc (or not resampled)
    nlohmann::json report = nlohmann::json::object();    // by axis: what was chosen and why
    std::vector<std::string> warnings;                   // for the tool to pass on (ToolContext::warn)
};

// steps[a]: output samples per input sample along input axis a, as input samples per output sample (< 1
// magnifies); empty = the axis is not resampled. thickness: the --slice-thickness text (auto, estimate or mm);
// throws UsageError when it is none of them.
SpectrumModelChoice choose_spectrum_models(const Volume& input, const std::array<std::optional<double>, 3>& steps,
                                           const std::string& thickness, fft::PlanCache& plans);

// --slice-thickness's help, shared by both tools.
extern const char* const slice_thickness_help;

}  // namespace fovea
