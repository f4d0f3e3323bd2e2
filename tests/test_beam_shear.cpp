// SPDX-License-Identifier: GPL-3.0-or-later
// rotate-scaled's library (issue 7, docs/methods.md 4.3): the beam-shear
// factorization, the frequency-domain shear passes and the spatial affine
// resampling, against the analytic values of a band-limited object.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>

#include "libresample/affine_resample.hpp"
#include "libresample/frequency_axis.hpp"
#include "tests/rotation_object.hpp"

using namespace fovea;
using fovea::testing::WindowedCosines;

namespace {

const AffineMethod all_methods[] = {AffineMethod::freq, AffineMethod::bspline3, AffineMethod::cubic,
                                    AffineMethod::linear, AffineMethod::nearest};

Geometry cube(std::size_t n, std::size_t nz, Vec3 spacing = {1.0, 1.0, 1.0}) {
    Geometry g;
    g.size = {n, n, nz};
    g.spacing = spacing;
    return g;
}

double max_abs_difference(const Mat3& a, const Mat3& b) {
    double e = 0.0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) e = std::max(e, std::abs(a[i][j] - b[i][j]));
    return e;
}

struct Errors {
    double rms = 0.0, max = 0.0;
};

// Output samples against the exact transformed object value(T(y)), relative to the object's bound.
Errors errors_against(const Volume& out, const WindowedCosines& o, const AffineTransform& t) {
    double sum = 0.0, worst = 0.0;
    const Geometry& g = out.geometry;
    for (std::size_t k = 0; k < g.size[2]; ++k)
        for (std::size_t j = 0; j < g.size[1]; ++j)
            for (std::size_t i = 0; i < g.size[0]; ++i) {
                const Vec3 y = g.index_to_physical({double(i), double(j), double(k)});
                const double d = double(out.at(i, j, k)) - o.value(t.apply(y));
                sum += d * d;
                worst = std::max(worst, std::abs(d));
            }
    return {std::sqrt(sum / double(g.voxel_count())) / o.bound(), worst / o.bound()};
}

Errors volume_errors(const Volume& a, const Volume& b, double bound) {
    double sum = 0.0, worst = 0.0;
    for (std::size_t i = 0; i < a.samples.size(); ++i) {
        const double d = double(a.samples[i]) - double(b.samples[i]);
        sum += d * d;
        worst = std::max(worst, std::abs(d));
    }
    return {std::sqrt(sum / double(a.samples.size())) / bound, worst / bound};
}

// Object motion R S about the centre: the resampling transform (output -> input) is its inverse.
AffineTransform motion(const Mat3& rotation, const Vec3& scale, const Vec3& centre) {
    Mat3 rs = rotation;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) rs[i][j] *= scale[j];
    return inverse(centred_transform(rs, centre, {0.0, 0.0, 0.0}));
}

}  // namespace

TEST_CASE("factorization: the passes compose to the matrix, with positive scales", "[rotate][factorization]") {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0), angle(-180.0, 180.0), scale(0.5, 2.0);
    for (int trial = 0; trial < 300; ++trial) {
        Mat3 l = axis_angle_rotation({u(rng), u(rng), u(rng)}, angle(rng));
        if (trial % 3 == 1) {  // rotation x anisotropic scale, R S
            const Vec3 s{scale(rng), scale(rng), scale(rng)};
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) l[i][j] *= s[j];
        }
        if (trial % 3 == 2)  // any non-singular matrix: a rotation plus a random perturbation
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) l[i][j] += 0.3 * u(rng);
        if (std::abs(determinant(l)) < 1e-3) continue;
        const ShearFactorization f = factor_shears(l);
        INFO("trial " << trial << " order " << f.order << " permutation " << f.permutation.describe());
        // Rounding of 3x3 products and inverses of well-conditioned matrices: ~1e-15 per entry.
        CHECK(max_abs_difference(composed_matrix(f), l) < 1e-12);
        CHECK(f.passes.size() <= 4);
        for (const auto& p : f.passes) CHECK(p.scale() > 0.0);
    }
}

TEST_CASE("factorization: 2-D rotations are Paeth's three shears, the residual within 45 degrees", "[rotate][factorization]") {
    for (double degrees = -44.0; degrees <= 44.0; degrees += 4.0) {
        if (degrees == 0.0) continue;
        const double a = degrees * 3.14159265358979323846 / 180.0;
        const ShearFactorization f = factor_shears(rotation_zyx(0, 0, degrees), {false, false, true});
        INFO(degrees << " degrees: " << f.order);
        CHECK(f.permutation.identity());
        REQUIRE(f.passes.size() == 3);
        // x-shear(-tan(a/2)) y-shear(sin a) x-shear(-tan(a/2)) or the same with x and y exchanged.
        const int first = f.passes[0].axis, second = f.passes[1].axis;
        CHECK(first != second);
        CHECK(f.passes[2].axis == first);
        for (const auto& p : f.passes) CHECK(p.scale() == Approx(1.0).margin(1e-12));
        CHECK(f.passes[0].max_shear() == Approx(std::tan(std::abs(a) / 2)).margin(1e-12));
        CHECK(f.passes[1].max_shear() == Approx(std::sin(std::abs(a))).margin(1e-12));
        CHECK(f.passes[2].max_shear() == Approx(std::tan(std::abs(a) / 2)).margin(1e-12));
    }
    // Beyond 45 degrees a 90-degree permutation takes the bulk: 100 = 90 + 10, 180 = flips only.
    const ShearFactorization f100 = factor_shears(rotation_zyx(0, 0, 100), {false, false, true});
    CHECK_FALSE(f100.permutation.identity());
    CHECK(f100.max_shear() == Approx(std::sin(10.0 * 3.14159265358979323846 / 180.0)).margin(1e-9));
    const ShearFactorization f180 = factor_shears(rotation_zyx(0, 0, 180), {false, false, true});
    CHECK(f180.passes.empty());
    CHECK(f180.permutation.flipped[0]);
    CHECK(f180.permutation.flipped[1]);
}

TEST_CASE("factorization: rotations of any angle keep shear factors of a residual within 45 degrees", "[rotate][factorization]") {
    // A design requirement rather than a derived bound: after the best signed permutation
    // the residual is within about 45 degrees of the identity, and the chosen chain's
    // shear factors must stay at most 1, the point where one pass doubles the extent
    // (2-D: tan(22.5) = 0.41 and sin(45) = 0.71 at the worst angle).
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1.0, 1.0), angle(-180.0, 180.0);
    double worst = 0.0;
    for (int trial = 0; trial < 500; ++trial) {
        const ShearFactorization f = factor_shears(axis_angle_rotation({u(rng), u(rng), u(rng)}, angle(rng)));
        worst = std::max(worst, f.max_shear());
    }
    INFO("largest shear factor over 500 random rotations: " << worst);
    CHECK(worst <= 1.0);
}

TEST_CASE("factorization: singular matrices are refused", "[rotate][factorization]") {
    Mat3 singular{{{1, 2, 3}, {2, 4, 6}, {0, 0, 1}}};
    CHECK_THROWS_WITH(factor_shears(singular), Catch::Contains("singular"));
    Mat3 zero{};
    CHECK_THROWS_AS(factor_shears(zero), std::invalid_argument);
}

TEST_CASE("frequency axis: per-beam offsets equal shifted maps, and no offsets change nothing", "[rotate][frequency]") {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    const std::size_t m = 37, beams = 5;
    std::vector<float> in(m * beams);
    for (std::size_t b = 0; b < beams; ++b)
        for (std::size_t t = 0; t < m; ++t) in[b * m + t] = float(std::cos(0.3 * double(t) + double(b)) + 0.1 * double(b));
    for (double step : {1.0, 0.8, 1.25}) {
        const std::size_t n = 41;
        const AxisMap base{m, n, 0.25, step};
        const double offsets[beams] = {0.0, 1.5, -3.25, 17.0, 100.125};
        FrequencyOptions shifted_options;
        shifted_options.beam_offsets = true;
        const FrequencyAxisResampler shifted_op(base, shifted_options, plans);
        std::vector<float> with_offsets(n * beams), without(n * beams);
        auto ws = shifted_op.make_workspace();
        shifted_op.apply_with_offsets({in.data(), 1, std::ptrdiff_t(m), beams}, {with_offsets.data(), 1, std::ptrdiff_t(n), beams}, *ws, offsets);
        shifted_op.apply({in.data(), 1, std::ptrdiff_t(m), beams}, {without.data(), 1, std::ptrdiff_t(n), beams}, *ws);
        for (std::size_t b = 0; b < beams; ++b) {
            const AxisMap moved{m, n, base.first + offsets[b], step};
            const FrequencyAxisResampler reference(moved, {}, plans);
            std::vector<float> expected(n);
            auto ws2 = reference.make_workspace();
            reference.apply({in.data() + b * m, 1, std::ptrdiff_t(m), 1}, {expected.data(), 1, std::ptrdiff_t(n), 1}, *ws2);
            for (std::size_t j = 0; j < n; ++j) {
                // The same interpolant; the phase is applied in a different order (float rounding ~1e-6).
                CHECK(with_offsets[b * n + j] == Approx(expected[j]).margin(2e-5));
                if (b == 0) CHECK(with_offsets[j] == without[j]);
            }
        }
    }
}

TEST_CASE("geometry: identity reproduces an oblique anisotropic grid, and the index map is exact", "[rotate][geometry]") {
    Geometry g;
    g.size = {20, 16, 9};
    g.spacing = {0.9, 1.1, 3.0};
    g.origin = {-10.0, 4.0, 2.5};
    g.direction = axis_angle_rotation({1.0, 2.0, 0.5}, 23.0);
    const AffineTransform identity{};
    const Geometry box = bounding_grid(g, identity, g.spacing);
    CHECK(box.size == g.size);
    for (int a = 0; a < 3; ++a) CHECK(box.origin[a] == Approx(g.origin[a]).margin(1e-9));
    const IndexAffine map = index_space_map(g, g, identity);
    CHECK(max_abs_difference(map.linear, identity3()) < 1e-12);
    for (int a = 0; a < 3; ++a) CHECK(std::abs(map.offset[a]) < 1e-12);

    // A transform: the index map sends output index u to the input index of T(y(u)).
    const AffineTransform t = centred_transform(axis_angle_rotation({0.3, -1.0, 0.2}, 37.0), g.centre(), {1.0, -2.0, 0.5});
    const Geometry out = bounding_grid(g, t, {1.0, 1.0, 1.0});
    const IndexAffine m2 = index_space_map(g, out, t);
    const Vec3 u{3.0, 5.0, 7.0};
    const Vec3 expected = g.physical_to_index(t.apply(out.index_to_physical(u)));
    const Vec3 got = multiply(m2.linear, u) + m2.offset;
    for (int a = 0; a < 3; ++a) CHECK(got[a] == Approx(expected[a]).margin(1e-9));
    // Every input corner maps inside the bounding grid.
    for (int c = 0; c < 8; ++c) {
        const Vec3 corner{c & 1 ? 19.0 : 0.0, c & 2 ? 15.0 : 0.0, c & 4 ? 8.0 : 0.0};
        const Vec3 idx = out.physical_to_index(inverse(t).apply(g.index_to_physical(corner)));
        for (int a = 0; a < 3; ++a) {
            CHECK(idx[a] >= -1e-6);
            CHECK(idx[a] <= double(out.size[a]) - 1 + 1e-6);
        }
    }
}

TEST_CASE("exact 90-degree rotations and flips are lossless index copies", "[rotate][frequency]") {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    const Geometry g = cube(12, 7);
    Volume v(g);
    for (std::size_t i = 0; i < v.samples.size(); ++i) v.samples[i] = float(i % 97) - 40.0f;
    for (const Mat3& r : {rotation_zyx(0, 0, 90), rotation_zyx(90, 0, 0), rotation_zyx(0, 180, 0), rotation_zyx(90, 0, 90)}) {
        const AffineTransform t = centred_transform(r, g.centre(), {0, 0, 0});
        AffineResampleReport rep;
        const Volume out = resample_affine(v, bounding_grid(g, t, g.spacing), t, {}, plans, 2, &rep);
        REQUIRE(rep.factorization);
        CHECK(rep.factorization->passes.empty());
        const Volume spatial = resample_affine(v, out.geometry, t, AffineResampleOptions{AffineMethod::nearest, 0.0f, false, {}}, plans, 2);
        // Nearest at exact integer positions is the same index copy.
        CHECK(out.samples == spatial.samples);
    }
}

TEST_CASE("band-limited object: rotations about each axis and an oblique axis, with and without scaling", "[rotate][accuracy]") {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    const std::size_t n = 48;
    const Geometry g = cube(n, n);
    const WindowedCosines object = fovea::testing::make_windowed_cosines(g.centre(), 4.0, 0.15);
    const Volume input = fovea::testing::sample_object(g, object);
    struct Case {
        const char* name;
        Mat3 rotation;
        Vec3 scale;
    };
    const Case cases[] = {
        {"30 deg about x", rotation_zyx(30, 0, 0), {1, 1, 1}},
        {"30 deg about y", rotation_zyx(0, 30, 0), {1, 1, 1}},
        {"30 deg about z", rotation_zyx(0, 0, 30), {1, 1, 1}},
        {"30 deg about (1,2,3)", axis_angle_rotation({1, 2, 3}, 30), {1, 1, 1}},
        {"130 deg about (1,-1,2)", axis_angle_rotation({1, -1, 2}, 130), {1, 1, 1}},
        {"30 deg about z, scale 1.2", rotation_zyx(0, 0, 30), {1.2, 1.2, 1.2}},
        {"30 deg about (1,2,3), scale 1.2", axis_angle_rotation({1, 2, 3}, 30), {1.2, 1.2, 1.2}},
        {"40 deg about (2,1,-1), scale 0.9,1.1,1.25", axis_angle_rotation({2, 1, -1}, 40), {0.9, 1.1, 1.25}},
    };
    for (const Case& c : cases) {
        const AffineTransform t = motion(c.rotation, c.scale, g.centre());
        const Geometry out_grid = bounding_grid(g, t, g.spacing);
        double freq_rms = 0.0, best_spatial = 1e300;
        for (AffineMethod m : all_methods) {
            AffineResampleReport rep;
            const Volume out = resample_affine(input, out_grid, t, AffineResampleOptions{m, 0.0f, false, {}}, plans, 2, &rep);
            const Errors e = errors_against(out, object, t);
            WARN(c.name << " " << affine_method_name(m) << ": rms " << e.rms << " max " << e.max
                        << (rep.factorization ? " order " + rep.factorization->order : std::string()));
            if (m == AffineMethod::freq) {
                freq_rms = e.rms;
                // As for the round trips (below): float rounding of up to 4 passes, some on the chirp-z path
                // (float chirps over ~100 samples), ~1e-6 RMS of the object's bound: RMS 1e-5, max 1e-4.
                CHECK(e.rms < 1e-5);
                CHECK(e.max < 1e-4);
            }
            else best_spatial = std::min(best_spatial, e.rms);
        }
        CHECK(freq_rms < best_spatial);
    }
}

namespace {

struct RoundTripRow {
    int dimension;
    double degrees;
    AffineMethod method;
    Errors error;
};

// +theta then -theta about `axis` through the centre, both onto the input grid.
std::vector<RoundTripRow> round_trip_sweep(int dimension) {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    const Geometry g = dimension == 2 ? cube(64, 1) : cube(48, 48);
    const WindowedCosines object = fovea::testing::make_windowed_cosines(g.centre(), dimension == 2 ? 5.0 : 4.0, 0.15);
    Volume input = fovea::testing::sample_object(g, object);
    const Vec3 axis = dimension == 2 ? Vec3{0, 0, 1} : Vec3{1, 2, 3};
    std::vector<RoundTripRow> rows;
    for (int degrees = 0; degrees <= 360; degrees += 15) {
        const AffineTransform there = motion(axis_angle_rotation(axis, degrees), {1, 1, 1}, g.centre());
        const AffineTransform back = inverse(there);
        for (AffineMethod m : all_methods) {
            const Volume rotated = resample_affine(input, g, there, AffineResampleOptions{m, 0.0f, false, {}}, plans, 2);
            const Volume returned = resample_affine(rotated, g, back, AffineResampleOptions{m, 0.0f, false, {}}, plans, 2);
            rows.push_back({dimension, double(degrees), m, volume_errors(returned, input, object.bound())});
        }
    }
    return rows;
}

void check_round_trips(const std::vector<RoundTripRow>& rows) {
    for (const auto& r : rows) {
        INFO(r.dimension << "-D " << r.degrees << " deg " << affine_method_name(r.method) << ": rms " << r.error.rms
                         << " max " << r.error.max);
        if (r.method != AffineMethod::freq) continue;
        // Bound for freq: the object is compact (zero beyond 6 sigma = 24 samples from the centre, inside the
        // grid at every angle) and its spectrum is below exp(-18) of the peak beyond 0.39 cycles per sample,
        // where the shears' spectral shear (f -> f (1 + |h|), |h| <= 0.71 in 3-D) could alias; what remains is
        // float rounding: ~6e-8 per sample, O(log2 P) eps per FFT, 2 FFTs x up to 4 passes x 2 resamplings,
        // so ~1e-6 RMS of the peak; the max over ~1e5 samples a few times more. Bounds: RMS 1e-5, max 1e-4.
        CHECK(r.error.rms < 1e-5);
        CHECK(r.error.max < 1e-4);
        // The best spatial method at the same angle is worse (except where everything is an exact copy).
        double best_spatial = 1e300;
        for (const auto& o : rows)
            if (o.dimension == r.dimension && o.degrees == r.degrees && o.method != AffineMethod::freq)
                best_spatial = std::min(best_spatial, o.error.rms);
        if (std::fmod(r.degrees, 90.0) != 0.0) CHECK(r.error.rms < best_spatial);
    }
}

void export_csv(const std::vector<RoundTripRow>& rows) {
    const char* path = std::getenv("FOVEA_ROUNDTRIP_CSV");
    if (!path) return;
    const bool fresh = !std::ifstream(path).good();
    std::ofstream csv(path, std::ios::app);
    if (fresh) csv << "dimension,degrees,method,rms_relative,max_relative\n";
    for (const auto& r : rows)
        csv << r.dimension << "," << r.degrees << "," << affine_method_name(r.method) << "," << r.error.rms << ","
            << r.error.max << "\n";
}

}  // namespace

TEST_CASE("round trip +theta then -theta, 0..360 in 15-degree steps, 2-D", "[rotate][roundtrip]") {
    const auto rows = round_trip_sweep(2);
    check_round_trips(rows);
    export_csv(rows);
}

TEST_CASE("round trip +theta then -theta, 0..360 in 15-degree steps, 3-D oblique axis", "[rotate][roundtrip]") {
    const auto rows = round_trip_sweep(3);
    check_round_trips(rows);
    export_csv(rows);
}

TEST_CASE("band-limited object on an oblique anisotropic grid: physical-space rotation, freq below every kernel", "[rotate][accuracy]") {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    Geometry g;
    g.size = {56, 48, 40};
    g.spacing = {1.0, 1.2, 1.5};
    g.direction = axis_angle_rotation({0.2, -1.0, 0.6}, 35.0);
    g.origin = {-20.0, 7.0, 3.0};
    // 6 sigma = 27 mm fits in the grid (half-extents 27.5, 28.2, 29.2 mm); along z a cycle per mm of 0.1 is
    // 0.15 per sample and the window's band, 6 / (2 pi sigma / 1.5 mm), reaches 0.47 cycles per sample.
    const WindowedCosines object = fovea::testing::make_windowed_cosines(g.centre(), 4.5, 0.1);
    const Volume input = fovea::testing::sample_object(g, object);
    const AffineTransform t = motion(axis_angle_rotation({1, 1, -2}, 25), {1.1, 1.1, 1.1}, g.centre());
    // The output grid: isotropic 1 mm, axis-aligned (not the input's direction): a registration's fixed image.
    Geometry out_grid;
    out_grid.size = {60, 60, 60};
    out_grid.origin = g.centre() - Vec3{29.5, 29.5, 29.5};
    double freq_rms = 0.0, best_spatial = 1e300;
    for (AffineMethod m : all_methods) {
        const Volume out = resample_affine(input, out_grid, t, AffineResampleOptions{m, 0.0f, false, {}}, plans, 2);
        const Errors e = errors_against(out, object, t);
        WARN("oblique anisotropic " << affine_method_name(m) << ": rms " << e.rms << " max " << e.max);
        if (m == AffineMethod::freq) freq_rms = e.rms;
        else best_spatial = std::min(best_spatial, e.rms);
    }
    // Same float-rounding bound as on the cubic grid.
    CHECK(freq_rms < 1e-5);
    CHECK(freq_rms < best_spatial);
}

TEST_CASE("intermediate buffers hold the sheared support and no more", "[rotate][frequency]") {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    const std::size_t n = 64;
    const Geometry g = cube(n, 1);
    Volume v(g, 1.0f);
    for (double degrees : {10.0, 30.0, 44.0}) {
        const AffineTransform t = motion(rotation_zyx(0, 0, degrees), {1, 1, 1}, g.centre());
        AffineResampleReport rep;
        resample_affine(v, bounding_grid(g, t, g.spacing), t, {}, plans, 1, &rep);
        REQUIRE(rep.factorization);
        REQUIRE(rep.factorization->passes.size() == 3);
        REQUIRE(rep.shear.intermediate_sizes.size() == 2);
        // The first pass shears the n-sample box [-0.5, n - 0.5] by h = tan(a/2) along its first axis: the data
        // then span n (1 + |h|) (continuous width); the buffer's first and last samples add 2 of margin each side
        // and at most 1 of rounding at each end, and it holds last - first + 1 samples: at most n (1 + |h|) + 7.
        // It never drops data. Its other axis keeps the input's n samples.
        const double h = std::tan(degrees * 3.14159265358979323846 / 360.0);
        const int a = rep.factorization->passes[0].axis;
        const double extent = double(rep.shear.intermediate_sizes[0][std::size_t(a)]);
        INFO(degrees << " degrees: first intermediate extent " << extent << ", sheared support " << double(n) * (1 + h));
        CHECK(extent >= double(n) * (1.0 + h));
        CHECK(extent <= double(n) * (1.0 + h) + 7.0);
        CHECK(rep.shear.intermediate_sizes[0][std::size_t(1 - a)] == n);
    }
}

TEST_CASE("the shears run in one shared buffer, and an rvalue input is freed", "[rotate][frequency]") {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    const Geometry g = cube(40, 24);
    Volume v(g);
    for (std::size_t k = 0; k < 24; ++k)
        for (std::size_t j = 0; j < 40; ++j)
            for (std::size_t i = 0; i < 40; ++i) v.at(i, j, k) = float(std::sin(0.3 * double(i)) + 0.01 * double(j * k));
    // 10 degrees (no permutation) and 100 degrees (a 90-degree permutation, then shears), with a scale that
    // changes the extents along the way.
    for (double degrees : {10.0, 100.0}) {
        const AffineTransform t = motion(rotation_zyx(0, 0, degrees), {1.2, 0.9, 1}, g.centre());
        const Geometry grid = bounding_grid(g, t, g.spacing);
        AffineResampleReport rep;
        const Volume shared = resample_affine(v, grid, t, {}, plans, 2, &rep);
        REQUIRE(rep.factorization);
        // The buffer holds each axis' largest extent over the intermediates and the output, and no more.
        Index3 extent = grid.size;
        for (const Index3& s : rep.shear.intermediate_sizes)
            for (int a = 0; a < 3; ++a) extent[a] = std::max(extent[a], s[a]);
        const std::size_t permuted = rep.factorization->permutation.identity() ? 0 : g.voxel_count();
        CHECK(rep.shear.peak_buffer_samples == extent[0] * extent[1] * extent[2] + permuted);
        CHECK(shared.samples.size() == grid.voxel_count());
        // The same samples, bit for bit, when the input is handed over; it is empty afterwards.
        Volume given = v;
        const Volume consumed = resample_affine(std::move(given), grid, t, {}, plans, 2, nullptr);
        CHECK(given.samples.empty());
        REQUIRE(consumed.samples.size() == shared.samples.size());
        CHECK(std::equal(consumed.samples.begin(), consumed.samples.end(), shared.samples.begin()));
        CHECK(consumed.geometry.size == grid.size);
    }
}
