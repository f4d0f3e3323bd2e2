// SPDX-License-Identifier: GPL-3.0-or-later
// Label maps by signed-distance interpolation (docs/methods.md 4.8): exact distances, only input labels out,
// smoother shapes than nearest neighbour across thick slices, label volumes kept.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <set>

#include "libresample/label_resample.hpp"
#include "libresample/separable_resample.hpp"

using namespace fovea;

namespace {

constexpr double pi = 3.14159265358979323846;

struct Ellipsoid {
    float label;
    Vec3 centre, radii;
    double angle;  // about z
};

// Nested ellipsoids (later ones painted over earlier ones), evaluated at a physical point.
float label_at(const std::vector<Ellipsoid>& shapes, const Vec3& p) {
    float out = 0.0f;
    for (const Ellipsoid& e : shapes) {
        const double c = std::cos(e.angle), s = std::sin(e.angle);
        const double dx = p[0] - e.centre[0], dy = p[1] - e.centre[1], dz = p[2] - e.centre[2];
        const double u = c * dx + s * dy, v = -s * dx + c * dy;
        if ((u / e.radii[0]) * (u / e.radii[0]) + (v / e.radii[1]) * (v / e.radii[1]) + (dz / e.radii[2]) * (dz / e.radii[2]) <= 1.0)
            out = e.label;
    }
    return out;
}

Volume painted(const std::vector<Ellipsoid>& shapes, const Geometry& g) {
    Volume v(g);
    for (std::size_t k = 0; k < g.size[2]; ++k)
        for (std::size_t j = 0; j < g.size[1]; ++j)
            for (std::size_t i = 0; i < g.size[0]; ++i)
                v.at(i, j, k) = label_at(shapes, g.index_to_physical({double(i), double(j), double(k)}));
    return v;
}

double mean_dice(const Volume& a, const Volume& b, const std::vector<float>& labels) {
    double sum = 0.0;
    for (float l : labels) {
        std::size_t both = 0, na = 0, nb = 0;
        for (std::size_t i = 0; i < a.samples.size(); ++i) {
            na += a.samples[i] == l, nb += b.samples[i] == l;
            both += a.samples[i] == l && b.samples[i] == l;
        }
        sum += 2.0 * double(both) / double(na + nb);
    }
    return sum / double(labels.size());
}

}  // namespace

TEST_CASE("distance_to_mm is the exact Euclidean distance on anisotropic grids", "[resample][labels]") {
    Geometry g;
    g.size = {9, 7, 5};
    g.spacing = {0.7, 1.3, 3.0};
    Volume v(g);
    std::mt19937 rng(5);
    std::vector<char> feature(g.voxel_count());
    for (auto& f : feature) f = rng() % 17 == 0;
    feature[3] = 1;
    const std::vector<double> d = distance_to_mm(v, feature);
    for (std::size_t k = 0; k < 5; ++k)
        for (std::size_t j = 0; j < 7; ++j)
            for (std::size_t i = 0; i < 9; ++i) {
                double best = std::numeric_limits<double>::infinity();
                for (std::size_t c = 0; c < 5; ++c)
                    for (std::size_t b = 0; b < 7; ++b)
                        for (std::size_t a = 0; a < 9; ++a)
                            if (feature[v.linear_index(a, b, c)])
                                best = std::min(best, std::hypot((double(a) - double(i)) * 0.7, (double(b) - double(j)) * 1.3,
                                                                 (double(c) - double(k)) * 3.0));
                CHECK(d[v.linear_index(i, j, k)] == Approx(best).epsilon(1e-12));
            }
    CHECK(std::isinf(distance_to_mm(v, std::vector<char>(g.voxel_count(), 0))[0]));
}

TEST_CASE("labels resampled across thick slices keep their values and volumes and beat nearest neighbour", "[resample][labels]") {
    // Nested ellipsoids sampled at 1 x 1 x 4 mm, resampled to 1 mm, scored against the shapes themselves.
    const std::vector<Ellipsoid> shapes{{1, {0, 0, 0}, {20, 15, 17}, 0.3}, {2, {3, -2, 2}, {12, 9, 10}, -0.5},
                                        {3, {-3, 2, -2}, {5, 4, 6}, 1.0}};
    Geometry coarse;
    coarse.size = {50, 44, 12};
    coarse.spacing = {1.0, 1.0, 4.0};
    coarse.origin = {-24.5, -21.5, -22.0};
    const Volume input = painted(shapes, coarse);
    GridRequest request;
    request.spacing = {1.0, 1.0, 1.0};
    const ResampleGrid grid = plan_output_grid(coarse, request);
    const Volume truth = painted(shapes, grid.output);
    fft::PlanCache plans(1);
    const auto with = [&](const char* method) {
        SeparableOptions so;
        so.method = method;
        return resample_labels(input, [&](const Volume& v) { return resample_separable(v, grid, so, plans, 2).volume; });
    };
    const LabelResampleResult nearest = with("nearest"), smooth = with("bspline3");
    const std::vector<float> labels{1, 2, 3};
    const double dice_nearest = mean_dice(nearest.volume, truth, labels), dice_smooth = mean_dice(smooth.volume, truth, labels);
    INFO("mean Dice: nearest " << dice_nearest << ", signed distance + bspline3 " << dice_smooth);
    // Measured 0.914 -> 0.954 here (a 2x larger 4-label version: 0.914 -> 0.948, SimpleITK's label-Gaussian 0.888).
    CHECK(dice_smooth > dice_nearest + 0.02);
    std::set<float> values(smooth.volume.samples.begin(), smooth.volume.samples.end());
    CHECK(values == std::set<float>{0, 1, 2, 3});
    REQUIRE(smooth.labels.size() == 4);
    for (const LabelCount& c : smooth.labels) {
        // Volumes in mm^3 (input voxels 4 mm^3, output 1 mm^3). A surface moved by a tenth of a millimetre on
        // average changes a volume V of surface area A by 0.1 A; for these shapes 0.1 A / V <= 5 %.
        const double before = 4.0 * double(c.input_voxels), after = double(c.output_voxels);
        INFO("label " << c.label << ": " << before << " -> " << after << " mm^3");
        CHECK(std::abs(after / before - 1.0) < 0.05);
    }
}

TEST_CASE("label resampling refuses what is not a label map, and one label stays one label", "[resample][labels]") {
    Geometry g;
    g.size = {6, 5, 4};
    g.spacing = {1.0, 1.0, 3.0};
    Volume v(g);
    for (float& x : v.samples) x = 7.0f;
    GridRequest request;
    request.spacing = {1.0, 1.0, 1.0};
    const ResampleGrid grid = plan_output_grid(g, request);
    fft::PlanCache plans(1);
    SeparableOptions so;
    so.method = "bspline3";
    const auto resample = [&](const Volume& x) { return resample_separable(x, grid, so, plans, 1).volume; };
    const LabelResampleResult one = resample_labels(v, resample);
    for (float x : one.volume.samples) CHECK(x == 7.0f);
    v.samples[5] = 2.5f;
    CHECK_THROWS_WITH(resample_labels(v, resample), Catch::Contains("label maps hold integers"));
    for (std::size_t i = 0; i < v.samples.size(); ++i) v.samples[i] = float(i);
    CHECK_THROWS_WITH(resample_labels(v, resample, 16), Catch::Contains("more than 16 distinct labels"));
}
