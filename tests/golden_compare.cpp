// golden-compare RESULT GOLDEN [--rtol R] [--atol A] [--rms-rtol Q] [--ignore-metadata]:
// the golden-file check (and the comparison of two tools' outputs).
// --rms-rtol: instead of per-sample tolerances, RMS(r - g) / RMS(g) <= Q.
// Geometry must match (sizes exactly, spacing/origin/direction to 1e-9
// relative: ITK writes "space directions" as spacing x direction in 17
// digits), fovea_* metadata exactly, samples to |r - g| <= atol + rtol |g|.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <string>

#include "tools/volume_io/volume_io.hpp"

namespace {

bool close(double a, double b, double rel) { return std::abs(a - b) <= rel * std::max({1.0, std::abs(a), std::abs(b)}); }

}  // namespace

int main(int argc, char** argv) {
    if (argc < 3) {
        std::cerr << "usage: golden-compare RESULT GOLDEN [--rtol R] [--atol A]\n";
        return 2;
    }
    double rtol = 1e-6, atol = 1e-6, rms_rtol = -1.0;
    bool ignore_metadata = false;
    for (int i = 3; i < argc; ++i) {
        const std::string flag = argv[i];
        if (flag == "--ignore-metadata") {
            ignore_metadata = true;
            continue;
        }
        if (i + 1 >= argc) {
            std::cerr << "golden-compare: " << flag << " needs a value\n";
            return 2;
        }
        if (flag == "--rtol") rtol = std::atof(argv[++i]);
        else if (flag == "--atol") atol = std::atof(argv[++i]);
        else if (flag == "--rms-rtol") rms_rtol = std::atof(argv[++i]);
        else {
            std::cerr << "golden-compare: unknown flag " << flag << "\n";
            return 2;
        }
    }
    try {
        const auto result = fovea::io::read_volume(argv[1]);
        const auto golden = fovea::io::read_volume(argv[2]);
        const auto& r = result.volume.geometry;
        const auto& g = golden.volume.geometry;
        int failures = 0;
        auto fail = [&](const std::string& what) {
            std::cerr << "golden-compare: " << argv[1] << ": " << what << "\n";
            ++failures;
        };
        if (r.size != g.size) fail("size differs from the golden file");
        for (int a = 0; a < 3; ++a) {
            if (!close(r.spacing[a], g.spacing[a], 1e-9)) fail("spacing differs on axis " + std::to_string(a));
            if (!close(r.origin[a], g.origin[a], 1e-9)) fail("origin differs on axis " + std::to_string(a));
            for (int c = 0; c < 3; ++c)
                if (!close(r.direction[a][c], g.direction[a][c], 1e-9)) fail("direction differs");
        }
        for (const auto& [key, value] : ignore_metadata ? fovea::Metadata{} : golden.volume.metadata)
            if (key.rfind("fovea_", 0) == 0 && result.volume.metadata.count(key) == 0) fail("metadata " + key + " missing");
            else if (key.rfind("fovea_", 0) == 0 && result.volume.metadata.at(key) != value) fail("metadata " + key + " differs");
        if (failures) return 1;
        if (rms_rtol >= 0.0) {
            double diff = 0.0, ref = 0.0;
            for (std::size_t i = 0; i < g.voxel_count(); ++i) {
                const double d = double(result.volume.samples[i]) - double(golden.volume.samples[i]);
                diff += d * d;
                ref += double(golden.volume.samples[i]) * double(golden.volume.samples[i]);
            }
            const double relative = std::sqrt(diff / std::max(ref, 1e-300));
            std::cout << "golden-compare: relative RMS difference " << relative << " (limit " << rms_rtol << ")\n";
            return relative <= rms_rtol ? 0 : 1;
        }
        double max_error = 0.0;
        std::size_t bad = 0, first_bad = 0;
        for (std::size_t i = 0; i < g.voxel_count(); ++i) {
            const double a = result.volume.samples[i], b = golden.volume.samples[i];
            const double err = std::abs(a - b);
            if (std::isnan(a) != std::isnan(b) || err > atol + rtol * std::abs(b)) {
                if (bad++ == 0) first_bad = i;
            }
            if (std::isfinite(err)) max_error = std::max(max_error, err);
        }
        std::cout << "golden-compare: " << g.voxel_count() << " samples, max |difference| " << max_error << "\n";
        if (bad) {
            fail(std::to_string(bad) + " samples outside the tolerance; first at linear index " + std::to_string(first_bad) +
                 ": " + std::to_string(result.volume.samples[first_bad]) + " vs golden " +
                 std::to_string(golden.volume.samples[first_bad]));
            return 1;
        }
        return 0;
    } catch (const std::exception& e) {
        std::cerr << "golden-compare: " << e.what() << "\n";
        return 1;
    }
}
