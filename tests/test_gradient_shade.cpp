// SPDX-License-Identifier: GPL-3.0-or-later
// gradient-shade's tool layer: the vector volume files (read back through ITK) and the iso-surface
// renderer against an analytic sphere.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "libfvr/projection.hpp"
#include "libresample/gradient_estimators.hpp"
#include "tools/gradient_shade_step.hpp"
#include "tools/volume_io/vector_volume_io.hpp"

using namespace fovea;

namespace {

std::filesystem::path scratch_folder() {
    const auto dir = std::filesystem::temp_directory_path() / ("fovea-gradient-io-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    return dir;
}

}  // namespace

TEST_CASE("vector volumes round-trip through NRRD and MetaImage with their geometry", "[gradient][io]") {
    io::VectorVolume v;
    v.geometry.size = {4, 3, 2};
    v.geometry.spacing = {0.7, 1.1, 2.5};
    v.geometry.origin = {-3.0, 12.5, 40.25};
    const double c = std::cos(0.4), s = std::sin(0.4);
    v.geometry.direction = Mat3{{{c, 0.0, s}, {0.0, 1.0, 0.0}, {-s, 0.0, c}}};
    for (std::size_t i = 0; i < 3 * v.geometry.voxel_count(); ++i) v.components.push_back(float(i) * 0.25f - 3.0f);
    v.metadata["fovea_gradient_estimator"] = "cubic-deriv a=-0.5";
    const auto dir = scratch_folder();
    // ITK reads what fovea's own writer wrote: raw and compressed, attached and detached.
    for (const char* name : {"g.nrrd", "gz.nrrd", "gz.nhdr", "g.mha", "gz.mha", "gz.mhd"}) {
        const std::string path = (dir / name).string();
        io::write_vector_volume(v, path, io::WriteOptions{io::PixelType::float32, name[1] == 'z', 1, 2});
        const io::VectorVolume back = io::read_vector_volume(path);
        INFO(name);
        CHECK(back.geometry.size == v.geometry.size);
        for (int a = 0; a < 3; ++a) {
            CHECK(back.geometry.spacing[a] == Approx(v.geometry.spacing[a]).margin(1e-12));
            CHECK(back.geometry.origin[a] == Approx(v.geometry.origin[a]).margin(1e-12));
            for (int b = 0; b < 3; ++b) CHECK(back.geometry.direction[a][b] == Approx(v.geometry.direction[a][b]).margin(1e-12));
        }
        CHECK(back.components.size() == v.components.size());
        CHECK(std::equal(back.components.begin(), back.components.end(), v.components.begin()));
    }
    std::filesystem::remove_all(dir);
}

TEST_CASE("iso-surface rendering of a sphere: hits, silhouette and Lambert + Phong shading", "[gradient][render]") {
    // 2R - (distance from the centre), sampled on 40^3 at 1 mm; the iso-surface at R is a sphere
    // of radius R = 12 mm. The ray through a pixel at distance rho from the sphere's axis first
    // meets it at s = p_perp - sqrt(R^2 - rho^2) d, with the outward normal n = s / R, so with
    // L toward the light and V = -d the shade is 0.1 + 0.65 max(0, n.L) + 0.25 max(0, (2 (n.L) n -
    // L).V)^24 (the latter only where n.L > 0).
    // Errors: trilinear interpolation of f shifts the surface by <= h^2 |f''| / 8 = 1/(8R) mm;
    // the cubic derivative's normal error is O(h^2 |f'''|) ~ 1/R^2 rad ~ 0.007; away from the rim
    // (rho < 0.8 R) the shade changes by at most 0.65 + 0.25 x 24 x 2 = 12.7 per radian of normal
    // tilt near the highlight, so 0.1 covers it; within 1 mm of the rim hit/miss is not asserted.
    Geometry g;
    g.size = {40, 40, 40};
    g.origin = {-19.5, -19.5, -19.5};
    Volume v(g);
    const double R = 12.0;
    for (std::size_t k = 0; k < 40; ++k)
        for (std::size_t j = 0; j < 40; ++j)
            for (std::size_t i = 0; i < 40; ++i)
                v.at(i, j, k) = float(2.0 * R - norm(g.index_to_physical({double(i), double(j), double(k)})));
    const gradient::GradientField field(v, {gradient::EstimatorKind::cubic_deriv, -0.5});
    struct Case {
        double az, el;
        Vec3 light;
    };
    for (const Case& c : {Case{0.0, 0.0, view_direction(0.0, 0.0)}, Case{35.0, 20.0, view_direction(35.0, 20.0)},
                          Case{35.0, 20.0, view_direction(80.0, -30.0)}}) {
        const Vec3 d = view_direction(c.az, c.el);
        const Vec3 L = -1.0 * normalized(c.light), V = -1.0 * d;
        const Detector det = default_detector(g, d, std::nullopt, std::size_t(41), std::size_t(41), 1.0);
        const Volume image = render_iso_surface(field, det, R, c.light, 0.25, 2);
        int checked = 0;
        double worst = 0.0;
        for (std::size_t j = 0; j < 41; ++j)
            for (std::size_t i = 0; i < 41; ++i) {
                const Vec3 p = det.pixel_position(double(i), double(j));
                const Vec3 p_perp = p - dot(p, d) * d;
                const double rho = norm(p_perp);
                const float shade = image.at(i, j, 0);
                if (rho > R + 1.0) CHECK(shade == 0.0f);
                if (rho < R - 1.0) CHECK(shade > 0.0f);
                if (rho >= 0.8 * R) continue;
                const Vec3 n = (1.0 / R) * (p_perp - std::sqrt(R * R - rho * rho) * d);
                const double lambert = dot(n, L);
                double expected = 0.1 + 0.65 * std::max(0.0, lambert);
                if (lambert > 0.0) expected += 0.25 * std::pow(std::max(0.0, dot((2.0 * lambert) * n - L, V)), 24.0);
                INFO("view " << c.az << "," << c.el << " pixel " << i << "," << j << " rho " << rho);
                CHECK(shade == Approx(std::min(1.0, expected)).margin(0.1));
                worst = std::max(worst, std::abs(shade - std::min(1.0, expected)));
                ++checked;
            }
        CHECK(checked > 250);  // pixel centres in the disc rho < 9.6 mm: about pi 9.6^2 = 290
        CHECK(worst < 0.1);  // measured here: below 0.002 for every case
    }
}
