// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Where methods measurably fail (docs/stability.md): the thresholds of the
// warnings the tools print, copied from the zones of
// docs/benchmarks/stability.json (tests/bench/stability_bench.py derives each
// by the rule stated there). tests/test_stability_zones.cpp fails when this
// file and that JSON disagree, so a re-measured map (tests/bench/run --only
// stability) must be carried over here on purpose.
#include <cstddef>
#include <string_view>

namespace fovea::stability {

// resample.periodic_jump: --boundary periodic on an axis whose end-to-end jump
// (end_to_end_jump, in typical neighbour steps) is above this: the wrap-around
// error near the ends exceeds 10 % of the signal's RMS.
inline constexpr double periodic_jump = 1.3;

// fvr.low_pad (by_interp): --pad below these makes the projection over 2x less
// accurate than the defaults (bspline3, pad 0.5, --premultiply auto), by aliasing.
// bspline3 has no such zone at the measured pads (0 to 1): 0 never warns.
inline constexpr double fvr_min_pad_linear = 0.45;
inline constexpr double fvr_min_pad_cubic = 0.1;
inline constexpr double fvr_min_pad_bspline3 = 0.0;

inline double fvr_min_pad(std::string_view interp) {
    if (interp == "linear") return fvr_min_pad_linear;
    if (interp == "cubic") return fvr_min_pad_cubic;
    return fvr_min_pad_bspline3;
}

// resample.short_axis: --method freq on a resampled axis of fewer samples than
// this over/undershoots the input's range by over 5 %.
inline constexpr std::size_t freq_min_axis_samples = 3;

// resample.extreme_ratio: a spatial kernel minifying at a factor at or below
// this aliases (its error over 10x freq's on content up to 0.43 cycles per sample).
inline constexpr double spatial_max_minification = 0.9;

}  // namespace fovea::stability
