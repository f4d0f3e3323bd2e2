#pragma once
// Real volumes from ../shared/data (DEVELOPERS.md): under CI (CI=true) a
// missing file is a failure; elsewhere the test says so and skips.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

#ifndef FOVEA_SHARED_DATA
#error "FOVEA_SHARED_DATA must name ../shared/data"
#endif

inline std::optional<std::string> shared_data(const std::string& name) {
    const std::filesystem::path path = std::filesystem::path(FOVEA_SHARED_DATA) / name;
    if (std::filesystem::exists(path)) return path.string();
    const char* ci = std::getenv("CI");
    if (ci && std::string(ci) == "true") FAIL("missing shared data file " << path.string() << " under CI");
    WARN("shared data file " << path.string() << " is missing; skipped (outside CI)");
    return std::nullopt;
}

inline const char* const shared_volumes[] = {
    "ct_head_promed0051.nrrd",       "ct_chest_ctchest4.nrrd",       "ct_chest_ctchest4.mha",
    "mr_brain_pd_oblique_series.nrrd", "mr_epi_oblique_aniso_vox.nrrd", "mr_epi_oblique_aniso_vox.mha",
};
