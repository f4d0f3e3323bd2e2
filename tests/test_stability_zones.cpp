// SPDX-License-Identifier: GPL-3.0-or-later
// The warning thresholds of the tools (tools/common/stability_zones.hpp) are
// the zones of the measured stability map (docs/benchmarks/stability.json,
// docs/stability.md): a re-measured map must be carried over on purpose.
#include <catch2/catch.hpp>

#include <fstream>
#include <nlohmann/json.hpp>

#include "tools/common/stability_zones.hpp"

using namespace fovea;

namespace {

nlohmann::json zone(const std::string& id) {
    std::ifstream in(std::string(FOVEA_SOURCE_DIR) + "/docs/benchmarks/stability.json");
    REQUIRE(in);
    const nlohmann::json map = nlohmann::json::parse(in);
    REQUIRE(map.at("schema") == "fovea-stability/1");
    REQUIRE_FALSE(map.at("smoke").get<bool>());  // thresholds come from a full run only
    for (const auto& z : map.at("zones"))
        if (z.at("id") == id) return z;
    FAIL("stability.json has no zone " << id);
    return {};
}

}  // namespace

TEST_CASE("stability zones: the tools warn at the thresholds the stability map measured", "[stability]") {
    CHECK(zone("resample.periodic_jump").at("threshold").get<double>() == stability::periodic_jump);
    const auto pads = zone("fvr.low_pad").at("by_interp");
    CHECK(pads.at("linear").get<double>() == stability::fvr_min_pad_linear);
    CHECK(pads.at("cubic").get<double>() == stability::fvr_min_pad_cubic);
    // No zone for bspline3 in the measured pads: the constant is 0 (never warns).
    if (pads.at("bspline3").is_null()) CHECK(stability::fvr_min_pad_bspline3 == 0.0);
    else CHECK(pads.at("bspline3").get<double>() == stability::fvr_min_pad_bspline3);
    CHECK(zone("fvr.linear_low_pad").at("threshold").get<double>() == stability::fvr_min_pad_linear);
    CHECK(zone("resample.short_axis").at("threshold").get<std::size_t>() == stability::freq_min_axis_samples);
    CHECK(zone("resample.extreme_ratio").at("threshold").get<double>() == stability::spatial_max_minification);
    // Measured, and nothing failed: no warning to give (docs/stability.md says so).
    CHECK(zone("resample.chirpz_length").at("threshold").is_null());
    CHECK(zone("rotate.near_180").at("threshold").is_null());
}
