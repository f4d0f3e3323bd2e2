// SPDX-License-Identifier: GPL-3.0-or-later
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>

#include "libresample/fft_plan_cache.hpp"
#include "libresample/volume.hpp"

using namespace fovea;

TEST_CASE("index_to_physical and physical_to_index are inverse for oblique geometry") {
    Geometry g;
    g.size = {10, 20, 5};
    g.spacing = {0.5, 1.25, 3.0};
    g.origin = {-10.0, 4.0, 22.5};
    const double c = std::cos(0.3), s = std::sin(0.3);
    g.direction = {{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
    const Vec3 idx{3.25, 7.5, 1.0};
    const Vec3 p = g.index_to_physical(idx);
    // Axis 1 of length 7.5*1.25 mm rotated about x.
    CHECK(p[0] == Approx(-10.0 + 3.25 * 0.5));
    CHECK(p[1] == Approx(4.0 + c * 7.5 * 1.25 - s * 3.0));
    CHECK(p[2] == Approx(22.5 + s * 7.5 * 1.25 + c * 3.0));
    const Vec3 back = g.physical_to_index(p);
    for (int a = 0; a < 3; ++a) CHECK(back[a] == Approx(idx[a]).margin(1e-12));
}

TEST_CASE("geometry_problem names the broken part") {
    Geometry g;
    g.size = {4, 4, 4};
    CHECK(geometry_problem(g).empty());
    g.size[1] = 0;
    CHECK(geometry_problem(g) == "axis 1 has size 0");
    g.size[1] = 4;
    g.spacing[2] = -1.0;
    CHECK(geometry_problem(g).find("axis 2 has spacing") == 0);
    g.spacing[2] = 1.0;
    g.direction[2] = {0, 1, 0};
    CHECK(geometry_problem(g) == "direction matrix is singular");
    g.direction = identity3();
    g.size = {std::size_t(1) << 40, std::size_t(1) << 40, 4};
    CHECK(geometry_problem(g) == "size overflows the addressable sample count");
}

TEST_CASE("value_range skips non-finite samples and counts them") {
    Geometry g;
    g.size = {4, 1, 1};
    Volume v(g);
    v.samples = {1.0f, -2.0f, std::numeric_limits<float>::quiet_NaN(), 5.0f};
    const ValueRange r = value_range(v);
    CHECK(r.min == -2.0f);
    CHECK(r.max == 5.0f);
    CHECK(r.non_finite == 1);
}

TEST_CASE("volume samples are aligned for SIMD FFT execution") {
    Geometry g;
    g.size = {3, 5, 7};
    Volume v(g);
    CHECK(reinterpret_cast<std::uintptr_t>(v.samples.data()) % simd_alignment == 0);
}

TEST_CASE("Volume(g) is zero-filled, Volume(g, Uninitialised) has the size and alignment, samples unset") {
    // AlignedAllocator default-initialises on value-initialisation; the fill constructor must still zero.
    Geometry g;
    g.size = {64, 64, 16};
    {
        Volume scratch(g, 7.0f);  // leaves non-zero memory behind for the next allocation to reuse
    }
    const Volume v(g);
    CHECK(std::all_of(v.samples.begin(), v.samples.end(), [](float s) { return s == 0.0f; }));
    const Volume u(g, Volume::Uninitialised{});
    CHECK(u.samples.size() == g.voxel_count());
    CHECK(reinterpret_cast<std::uintptr_t>(u.samples.data()) % simd_alignment == 0);
    const fft::ComplexVector c(1000);
    CHECK(std::all_of(c.begin(), c.end(), [](fft::Complex z) { return z == fft::Complex(0.0f); }));
}
