// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// The small volume type every library and tool works on (docs/methods.md 1):
// float32 samples, x fastest; geometry exactly as ITK / NRRD define it.
#include <array>
#include <cstddef>
#include <map>
#include <vector>
#include <string>

#include "libresample/aligned_allocator.hpp"

namespace fovea {

using Vec3 = std::array<double, 3>;
using Index3 = std::array<std::size_t, 3>;
// Row-major 3x3; column c is the physical direction of index axis c.
using Mat3 = std::array<std::array<double, 3>, 3>;

Mat3 identity3();
Mat3 transpose(const Mat3& m);
Mat3 multiply(const Mat3& a, const Mat3& b);
Vec3 multiply(const Mat3& m, const Vec3& v);
double determinant(const Mat3& m);
// Throws std::invalid_argument when |det| is below 1e-12.
Mat3 inverse(const Mat3& m);
Vec3 column(const Mat3& m, int c);

double dot(const Vec3& a, const Vec3& b);
Vec3 cross(const Vec3& a, const Vec3& b);
double norm(const Vec3& a);
Vec3 normalized(const Vec3& a);
Vec3 operator+(const Vec3& a, const Vec3& b);
Vec3 operator-(const Vec3& a, const Vec3& b);
Vec3 operator*(double s, const Vec3& a);

struct Geometry {
    Index3 size{1, 1, 1};
    Vec3 spacing{1.0, 1.0, 1.0};
    Vec3 origin{0.0, 0.0, 0.0};  // physical centre of voxel (0,0,0)
    Mat3 direction = identity3();

    std::size_t voxel_count() const { return size[0] * size[1] * size[2]; }
    // origin + D * diag(spacing) * index, for continuous indices.
    Vec3 index_to_physical(const Vec3& index) const;
    Vec3 physical_to_index(const Vec3& point) const;
    // Physical centre of the field of view (midpoint between first and last voxel centres).
    Vec3 centre() const;
    bool operator==(const Geometry&) const = default;
};

// The ways a geometry can be unusable, as one message; empty when fine.
std::string geometry_problem(const Geometry& g);

using Metadata = std::map<std::string, std::string>;

struct Volume {
    Geometry geometry;
    AlignedVector<float> samples;
    Metadata metadata;

    Volume() = default;
    explicit Volume(const Geometry& g, float fill = 0.0f)
        : geometry(g), samples(g.voxel_count(), fill) {}
    // Samples left unset, for outputs every sample of which is written next.
    struct Uninitialised {};
    Volume(const Geometry& g, Uninitialised) : geometry(g), samples(g.voxel_count()) {}

    const Index3& size() const { return geometry.size; }
    std::size_t linear_index(std::size_t i, std::size_t j, std::size_t k) const {
        return i + geometry.size[0] * (j + geometry.size[1] * k);
    }
    float& at(std::size_t i, std::size_t j, std::size_t k) { return samples[linear_index(i, j, k)]; }
    float at(std::size_t i, std::size_t j, std::size_t k) const { return samples[linear_index(i, j, k)]; }
};

struct ValueRange {
    float min = 0.0f;
    float max = 0.0f;
    std::size_t non_finite = 0;
};
ValueRange value_range(const Volume& v);
// Over any float samples (e.g. every component of a vector volume).
ValueRange value_range(const float* samples, std::size_t count);
// The samples on the volume's six faces, each once (x fastest): what its background is judged from.
std::vector<float> face_samples(const Volume& v);

}  // namespace fovea
