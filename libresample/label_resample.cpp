// SPDX-License-Identifier: GPL-3.0-or-later
#include "libresample/label_resample.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>

namespace fovea {

std::vector<std::int64_t> distinct_labels(const Volume& v, std::size_t max_labels) {
    std::set<std::int64_t> seen;
    for (float x : v.samples) {
        // Labels beyond 2^24 do not survive float samples exactly.
        if (!std::isfinite(x) || x != std::floor(x) || std::abs(x) > 16777216.0f)
            throw std::invalid_argument("label maps hold integers (up to 2^24 in magnitude); found " + std::to_string(x));
        if (seen.insert(std::int64_t(x)).second && seen.size() > max_labels)
            throw std::invalid_argument("more than " + std::to_string(max_labels) +
                                        " distinct labels (each costs one resampling of the volume)");
    }
    return {seen.begin(), seen.end()};
}

namespace {

// Felzenszwalb & Huttenlocher's 1-D squared distance transform (2012) over samples `w` mm apart: d[p] =
// min_q (w (p - q))^2 + f[q], exact, O(n). `v`, `z` are scratch of n and n + 1 entries.
void squared_distance_1d(const double* f, double* d, std::size_t n, double w, std::vector<std::size_t>& v,
                         std::vector<double>& z) {
    constexpr double inf = std::numeric_limits<double>::infinity();
    std::size_t k = 0;
    std::size_t first = 0;
    while (first < n && f[first] == inf) ++first;
    if (first == n) {
        for (std::size_t p = 0; p < n; ++p) d[p] = inf;
        return;
    }
    v[0] = first;
    z[0] = -inf, z[1] = inf;
    for (std::size_t q = first + 1; q < n; ++q) {
        if (f[q] == inf) continue;
        const double xq = w * double(q);
        double s;
        for (;;) {
            const double xv = w * double(v[k]);
            s = ((f[q] + xq * xq) - (f[v[k]] + xv * xv)) / (2.0 * (xq - xv));
            if (s > z[k] || k == 0) break;
            --k;
        }
        if (s <= z[k] && k == 0) {  // q's parabola is below v[0]'s everywhere
            v[0] = q, z[0] = -inf, z[1] = inf;
            continue;
        }
        ++k;
        v[k] = q, z[k] = s, z[k + 1] = inf;
    }
    k = 0;
    for (std::size_t p = 0; p < n; ++p) {
        const double xp = w * double(p);
        while (z[k + 1] < xp) ++k;
        const double dx = xp - w * double(v[k]);
        d[p] = dx * dx + f[v[k]];
    }
}

}  // namespace

std::vector<double> distance_to_mm(const Volume& v, const std::vector<char>& feature) {
    constexpr double inf = std::numeric_limits<double>::infinity();
    const Index3& n = v.size();
    std::vector<double> d2(feature.size());
    for (std::size_t i = 0; i < d2.size(); ++i) d2[i] = feature[i] ? 0.0 : inf;
    const std::size_t longest = std::max({n[0], n[1], n[2]});
    std::vector<double> line(longest), out(longest), z(longest + 1);
    std::vector<std::size_t> hull(longest);
    const std::size_t stride[3] = {1, n[0], n[0] * n[1]};
    for (int a = 0; a < 3; ++a) {
        const int u = a == 0 ? 1 : 0, w = a == 2 ? 1 : 2;
        for (std::size_t j = 0; j < n[w]; ++j)
            for (std::size_t i = 0; i < n[u]; ++i) {
                const std::size_t base = i * stride[u] + j * stride[w];
                for (std::size_t t = 0; t < n[a]; ++t) line[t] = d2[base + t * stride[a]];
                squared_distance_1d(line.data(), out.data(), n[a], v.geometry.spacing[a], hull, z);
                for (std::size_t t = 0; t < n[a]; ++t) d2[base + t * stride[a]] = out[t];
            }
    }
    for (double& x : d2) x = std::sqrt(x);
    return d2;
}

LabelResampleResult resample_labels(const Volume& labels, const std::function<Volume(const Volume&)>& resample,
                                    std::size_t max_labels) {
    const std::vector<std::int64_t> values = distinct_labels(labels, max_labels);
    LabelResampleResult out;
    Volume indicator(labels.geometry, Volume::Uninitialised{});  // each label's signed distance in turn
    std::vector<float> best;
    // Distances beyond the grid's diagonal change nothing and would overflow the interpolants: capped there.
    const Index3& n = labels.size();
    const Vec3& s = labels.geometry.spacing;
    const double cap = std::sqrt(std::pow(double(n[0]) * s[0], 2) + std::pow(double(n[1]) * s[1], 2) +
                                 std::pow(double(n[2]) * s[2], 2));
    std::vector<char> in(labels.samples.size()), out_of(labels.samples.size());
    for (std::int64_t label : values) {
        const float l = float(label);
        std::size_t inside = 0;
        for (std::size_t i = 0; i < labels.samples.size(); ++i) {
            in[i] = labels.samples[i] == l;
            out_of[i] = !in[i];
            inside += std::size_t(in[i]);
        }
        // Signed distance, negative inside: the 0 level lies halfway between an inside and an outside voxel centre.
        const std::vector<double> outside = distance_to_mm(labels, in), inner = distance_to_mm(labels, out_of);
        for (std::size_t i = 0; i < labels.samples.size(); ++i)
            indicator.samples[i] = float(std::clamp(outside[i] - inner[i], -cap, cap));
        const Volume r = resample(indicator);
        if (out.volume.samples.empty()) {
            out.volume = Volume(r.geometry);
            out.volume.metadata = labels.metadata;
            best.assign(r.samples.size(), std::numeric_limits<float>::infinity());
        }
        if (r.samples.size() != best.size()) throw std::logic_error("resample_labels: the outputs' grids differ");
        for (std::size_t i = 0; i < best.size(); ++i)
            if (r.samples[i] < best[i]) best[i] = r.samples[i], out.volume.samples[i] = l;
        out.labels.push_back({label, inside, 0});
    }
    std::size_t k = 0;  // out.labels is ascending: count by a running search from the last hit
    for (float x : out.volume.samples) {
        if (float(out.labels[k].label) != x)
            k = std::size_t(std::lower_bound(out.labels.begin(), out.labels.end(), std::int64_t(x),
                                             [](const LabelCount& c, std::int64_t v) { return c.label < v; }) -
                            out.labels.begin());
        ++out.labels[k].output_voxels;
    }
    return out;
}

}  // namespace fovea
