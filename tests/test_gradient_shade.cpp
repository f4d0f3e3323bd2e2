// SPDX-License-Identifier: GPL-3.0-or-later
// gradient-shade's tool layer: the vector volume files (read back through ITK) and the iso-surface
// renderer against an analytic sphere.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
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
    // f = R + (R^2 - |x|^2) / (2R), sampled on 40^3 at 1 mm; the iso-surface f = R is the sphere of
    // radius R = 12 mm. A quadratic, so the estimators that reproduce quadratics (cubic-deriv a = -0.5,
    // bspline3-deriv, central, intermediate: the grid differences are exact and trilinear interpolation
    // reproduces the linear gradient) return its exact gradient -x/R wherever they are evaluated, and
    // the only approximation left is the surface: the renderer hits the trilinear interpolant of the
    // samples (the same surface for every estimator), found here independently by a fine march and
    // bisection in double. The expected shade is then 0.1 + 0.65 max(0, n.L) + 0.25 max(0, (2 (n.L) n -
    // L).V)^24 (the latter only where n.L > 0) with n = x_hit / |x_hit| and V = -d.
    // Tolerance, derived: float samples of |f| <= 40 carry 2.4e-6; the derivative weights (sum |d| <= 3,
    // the Keys derivative at t = 1/2) times the value weights across (sum |w| <= 1.25 each) give
    // <= 1.1e-5 per component of a gradient of length |x|/R = 1, 2e-5 rad of normal; the shade moves
    // by at most 0.65 + 0.25 x 24 x 2 = 12.7 per radian: 2.5e-4, plus the renderer's hit (bisection to
    // 2^-20 of its 0.25 mm step, then the secant) and float output rounding, both below 1e-6: 3e-4.
    // bspline3-deriv's prefilter also feels the mirrored faces (the quadratic is not mirror-symmetric
    // there) through |z|^d, |z| = 0.268, d >= 7 voxels: 1e-4 x the slope 1.6 of f there, within it.
    // Measured: 1e-6 (cubic-deriv, central, intermediate), 1.3e-5 (bspline3-deriv). An estimator that
    // does not reproduce ramps (cubic-deriv a = -1) must miss it by far (measured 0.36). Within 1 mm of the rim hit/miss is not
    // asserted; beyond rho = 0.8 R the shade is not (grazing rays).
    Geometry g;
    g.size = {40, 40, 40};
    g.origin = {-19.5, -19.5, -19.5};
    Volume v(g);
    const double R = 12.0;
    auto f = [&](const Vec3& x) { return R + (R * R - dot(x, x)) / (2.0 * R); };
    for (std::size_t k = 0; k < 40; ++k)
        for (std::size_t j = 0; j < 40; ++j)
            for (std::size_t i = 0; i < 40; ++i) v.at(i, j, k) = float(f(g.index_to_physical({double(i), double(j), double(k)})));
    // The trilinear interpolant of the samples at a physical point (identity direction, unit spacing).
    auto trilinear = [&](const Vec3& p) {
        const Vec3 q = g.physical_to_index(p);
        const int i = int(std::floor(q[0])), j = int(std::floor(q[1])), k = int(std::floor(q[2]));
        const double tx = q[0] - i, ty = q[1] - j, tz = q[2] - k;
        double sum = 0.0;
        for (int c = 0; c < 8; ++c) {
            const int bx = c & 1, by = (c >> 1) & 1, bz = (c >> 2) & 1;
            sum += (bx ? tx : 1 - tx) * (by ? ty : 1 - ty) * (bz ? tz : 1 - tz) *
                   double(v.at(std::size_t(i + bx), std::size_t(j + by), std::size_t(k + bz)));
        }
        return sum;
    };
    struct Case {
        double az, el;
        Vec3 light;
    };
    const std::vector<Case> cases{Case{0.0, 0.0, view_direction(0.0, 0.0)}, Case{35.0, 20.0, view_direction(35.0, 20.0)},
                                  Case{35.0, 20.0, view_direction(80.0, -30.0)}};
    auto worst_shade_error = [&](const gradient::GradientField& field, bool assert_pixels) {
        double worst = 0.0;
        for (const Case& c : cases) {
            const Vec3 d = view_direction(c.az, c.el);
            const Vec3 L = -1.0 * normalized(c.light), V = -1.0 * d;
            const Detector det = default_detector(g, d, std::nullopt, std::size_t(41), std::size_t(41), 1.0);
            const Volume image = render_iso_surface(field, det, R, c.light, 0.25, 2);
            int checked = 0;
            for (std::size_t j = 0; j < 41; ++j)
                for (std::size_t i = 0; i < 41; ++i) {
                    const Vec3 p = det.pixel_position(double(i), double(j));
                    const Vec3 p_perp = p - dot(p, d) * d;
                    const double rho = norm(p_perp);
                    const float shade = image.at(i, j, 0);
                    if (assert_pixels && rho > R + 1.0) CHECK(shade == 0.0f);
                    if (assert_pixels && rho < R - 1.0) CHECK(shade > 0.0f);
                    if (rho >= 0.8 * R) continue;
                    // The first crossing of the trilinear surface along p_perp + s d, from outside.
                    double s = -19.0, previous = trilinear(p_perp + s * d) - R;
                    while (previous < 0.0 && s < 0.0) {
                        const double next = trilinear(p_perp + (s + 0.05) * d) - R;
                        if (next >= 0.0) break;
                        previous = next;
                        s += 0.05;
                    }
                    double lo = s, hi = s + 0.05;
                    for (int k = 0; k < 60; ++k) {
                        const double mid = 0.5 * (lo + hi);
                        (trilinear(p_perp + mid * d) - R < 0.0 ? lo : hi) = mid;
                    }
                    const Vec3 hit = p_perp + (0.5 * (lo + hi)) * d;
                    const Vec3 n = normalized(hit);
                    const double lambert = dot(n, L);
                    double expected = 0.1 + 0.65 * std::max(0.0, lambert);
                    if (lambert > 0.0) expected += 0.25 * std::pow(std::max(0.0, dot((2.0 * lambert) * n - L, V)), 24.0);
                    expected = std::min(1.0, expected);
                    if (assert_pixels) {
                        INFO(gradient::estimator_label(field.spec()) << " view " << c.az << "," << c.el << " pixel " << i << ","
                                                                     << j << " rho " << rho);
                        CHECK(shade == Approx(expected).margin(3e-4));
                    }
                    worst = std::max(worst, std::abs(shade - expected));
                    ++checked;
                }
            if (assert_pixels) CHECK(checked > 250);  // pixel centres with rho < 9.6 mm: about pi 9.6^2 = 290
        }
        return worst;
    };
    for (const gradient::EstimatorKind kind : {gradient::EstimatorKind::cubic_deriv, gradient::EstimatorKind::bspline3_deriv,
                                               gradient::EstimatorKind::central, gradient::EstimatorKind::intermediate}) {
        const gradient::GradientField field(v, {kind, -0.5});
        const double worst = worst_shade_error(field, true);
        std::printf("sphere render: %s worst shade error %.3g\n", gradient::estimator_label(field.spec()).c_str(), worst);
        CHECK(worst < 3e-4);
    }
    const gradient::GradientField ramp_failing(v, {gradient::EstimatorKind::cubic_deriv, -1.0});
    const double failing = worst_shade_error(ramp_failing, false);
    std::printf("sphere render: cubic-deriv a=-1 worst shade error %.3g\n", failing);
    CHECK(failing > 10 * 3e-4);
}
