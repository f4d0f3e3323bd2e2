// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/volume.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace fovea {

Mat3 identity3() { return {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}; }

Mat3 transpose(const Mat3& m) {
    Mat3 t{};
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) t[r][c] = m[c][r];
    return t;
}

Mat3 multiply(const Mat3& a, const Mat3& b) {
    Mat3 p{};
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
            for (int k = 0; k < 3; ++k) p[r][c] += a[r][k] * b[k][c];
    return p;
}

Vec3 multiply(const Mat3& m, const Vec3& v) {
    Vec3 r{};
    for (int i = 0; i < 3; ++i) r[i] = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
    return r;
}

double determinant(const Mat3& m) {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

Mat3 inverse(const Mat3& m) {
    const double det = determinant(m);
    if (!(std::abs(det) > 1e-12)) throw std::invalid_argument("singular 3x3 matrix");
    Mat3 inv{};
    inv[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    inv[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det;
    inv[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det;
    inv[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) / det;
    inv[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
    inv[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det;
    inv[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) / det;
    inv[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det;
    inv[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
    return inv;
}

Vec3 column(const Mat3& m, int c) { return {m[0][c], m[1][c], m[2][c]}; }

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
Vec3 normalized(const Vec3& a) {
    const double n = norm(a);
    if (!(n > 0.0) || !std::isfinite(n)) throw std::invalid_argument("zero or non-finite vector");
    return (1.0 / n) * a;
}
Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 operator-(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 operator*(double s, const Vec3& a) { return {s * a[0], s * a[1], s * a[2]}; }

Vec3 Geometry::index_to_physical(const Vec3& index) const {
    const Vec3 scaled{index[0] * spacing[0], index[1] * spacing[1], index[2] * spacing[2]};
    return origin + multiply(direction, scaled);
}

Vec3 Geometry::physical_to_index(const Vec3& point) const {
    const Vec3 scaled = multiply(inverse(direction), point - origin);
    return {scaled[0] / spacing[0], scaled[1] / spacing[1], scaled[2] / spacing[2]};
}

Vec3 Geometry::centre() const {
    return index_to_physical({0.5 * double(size[0] - 1), 0.5 * double(size[1] - 1), 0.5 * double(size[2] - 1)});
}

std::string geometry_problem(const Geometry& g) {
    std::ostringstream why;
    for (int a = 0; a < 3; ++a) {
        if (g.size[a] == 0) {
            why << "axis " << a << " has size 0";
            return why.str();
        }
        if (!(g.spacing[a] > 0.0) || !std::isfinite(g.spacing[a])) {
            why << "axis " << a << " has spacing " << g.spacing[a] << " (must be finite and > 0)";
            return why.str();
        }
        if (!std::isfinite(g.origin[a])) return "origin is not finite";
    }
    const std::size_t limit = std::numeric_limits<std::size_t>::max() / sizeof(float);
    if (g.size[0] > limit / g.size[1] || g.size[0] * g.size[1] > limit / g.size[2])
        return "size overflows the addressable sample count";
    for (const auto& row : g.direction)
        for (double v : row)
            if (!std::isfinite(v)) return "direction is not finite";
    if (!(std::abs(determinant(g.direction)) > 1e-6)) return "direction matrix is singular";
    return {};
}

std::vector<float> face_samples(const Volume& v) {
    const Index3& n = v.size();
    std::vector<float> faces;
    faces.reserve(2 * (n[0] * n[1] + n[1] * n[2] + n[0] * n[2]));
    for (std::size_t k = 0; k < n[2]; ++k)
        for (std::size_t j = 0; j < n[1]; ++j) {
            const float* row = v.samples.data() + n[0] * (j + n[1] * k);
            if (j == 0 || k == 0 || j + 1 == n[1] || k + 1 == n[2]) {
                faces.insert(faces.end(), row, row + n[0]);  // a whole row on a face
            } else {
                faces.push_back(row[0]);  // an interior row meets the faces at its ends only
                if (n[0] > 1) faces.push_back(row[n[0] - 1]);
            }
        }
    return faces;
}

ValueRange value_range(const Volume& v) { return value_range(v.samples.data(), v.samples.size()); }

ValueRange value_range(const float* samples, std::size_t count) {
    ValueRange r{std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(), 0};
    for (std::size_t i = 0; i < count; ++i) {
        const float s = samples[i];
        if (!std::isfinite(s)) {
            ++r.non_finite;
            continue;
        }
        r.min = std::min(r.min, s);
        r.max = std::max(r.max, s);
    }
    if (r.min > r.max) r.min = r.max = 0.0f;
    return r;
}

}  // namespace fovea
