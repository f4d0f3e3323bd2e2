// SPDX-License-Identifier: GPL-3.0-or-later
// fovea-volume-compare: is a volume A equal to a reference B (a golden file) within
// tolerances? Geometry first (size exactly, spacing/origin/direction to a
// relative tolerance), fovea_* metadata of B, then the samples: per sample
// |a - b| <= atol + rtol |b|, or RMS(a - b) / RMS(b) <= Q. One line on stdout;
// exit 0 equal, 3 different, 1 bad input, 2 usage.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/tool.hpp"
#include "tools/volume_io/volume_io.hpp"
#include "tools/volume_io/volume_outputs.hpp"

namespace {

using namespace fovea;

constexpr int exit_different = 3;

struct Options {
    std::string a, b;
    double atol = 1e-6;
    double rtol = 1e-6;
    std::optional<double> rms_rtol;
    double geometry_tol = 1e-9;
    std::string mask;
    bool ignore_metadata = false;
    std::string diff_out;
};

std::string num(double v, int digits = 3) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    char text[64];
    std::snprintf(text, sizeof text, "%.*g", digits, v);
    return text;
}

std::string value(double v) { return num(v, 9); }  // a float sample, exactly

// A tolerance as given: the shortest text that reads back as the same double.
std::string exact(double v) {
    if (!std::isfinite(v)) return num(v);
    char text[64];
    const auto end = std::to_chars(text, text + sizeof text, v).ptr;
    return std::string(text, end);
}

// Built by appending: GCC 12 at -O3 warns falsely (-Wrestrict) on "(" + std::string.
std::string triple(const Vec3& v, int digits = 6) {
    std::string out = "(";
    out.append(num(v[0], digits)).append(", ").append(num(v[1], digits)).append(", ").append(num(v[2], digits)).append(")");
    return out;
}

std::string size_text(const Index3& s) {
    return std::to_string(s[0]) + " x " + std::to_string(s[1]) + " x " + std::to_string(s[2]);
}

// golden-compare's test: relative to the larger magnitude, but never tighter
// than absolute (origins and direction components near 0).
bool close(double a, double b, double tol) { return std::abs(a - b) <= tol * std::max({1.0, std::abs(a), std::abs(b)}); }

// What differs between two geometries, one entry per item; empty when they match.
std::vector<std::string> geometry_mismatches(const Geometry& a, const Geometry& b, double tol, const std::string& a_name = "A") {
    std::vector<std::string> out;
    const std::string A = "(" + a_name + " ";
    if (a.size != b.size) out.push_back("size differs " + A + size_text(a.size) + ", B " + size_text(b.size) + ")");
    for (int k = 0; k < 3; ++k)
        if (!close(a.spacing[k], b.spacing[k], tol))
            out.push_back("spacing differs on axis " + std::to_string(k) + " " + A + value(a.spacing[k]) + ", B " +
                          value(b.spacing[k]) + " mm)");
    for (int k = 0; k < 3; ++k)
        if (!close(a.origin[k], b.origin[k], tol))
            out.push_back("origin differs on axis " + std::to_string(k) + " " + A + value(a.origin[k]) + ", B " +
                          value(b.origin[k]) + " mm)");
    for (int k = 0; k < 3; ++k) {
        bool same = true;
        for (int r = 0; r < 3; ++r) same = same && close(a.direction[r][k], b.direction[r][k], tol);
        if (!same)
            out.push_back("direction of axis " + std::to_string(k) + " differs " + A + triple(column(a.direction, k), 9) +
                          ", B " + triple(column(b.direction, k), 9) + ")");
    }
    return out;
}

std::string quoted(std::string v) {
    std::replace(v.begin(), v.end(), '\n', ' ');
    if (v.size() > 60) v = v.substr(0, 57) + "...";
    return "'" + v + "'";
}

// fovea_* keys of the reference must be present and equal in A (the golden
// tests rely on it: a golden made with other tool parameters is not "equal").
std::vector<std::string> metadata_mismatches(const Metadata& a, const Metadata& b) {
    std::vector<std::string> out;
    for (const auto& [key, v] : b) {
        if (key.rfind("fovea_", 0) != 0) continue;
        const auto it = a.find(key);
        if (it == a.end()) out.push_back("metadata " + key + " missing in A (B " + quoted(v) + ")");
        else if (it->second != v) out.push_back("metadata " + key + " differs (A " + quoted(it->second) + ", B " + quoted(v) + ")");
    }
    return out;
}

std::string join(const std::vector<std::string>& items, const std::string& separator) {
    std::string out;
    for (const auto& item : items) out += (out.empty() ? "" : separator) + item;
    return out;
}

struct Voxel {
    std::size_t linear = 0;
    double a = 0.0, b = 0.0;
};

struct SampleStats {
    std::size_t compared = 0;
    std::size_t outside = 0;         // failing samples (per-sample mode), or the non-finite mismatches (RMS mode)
    std::size_t nan_mismatches = 0;  // NaN in one of A and B only
    std::size_t inf_mismatches = 0;  // an infinity against another value (not NaN)
    std::size_t finite_pairs = 0;
    double max_abs = 0.0;
    double sum_d2 = 0.0, sum_b2 = 0.0;
    std::optional<Voxel> worst;          // the (first) largest |a - b| among finite pairs, if not 0
    bool worst_outside = false;          // that voxel is outside the tolerance
    std::optional<Voxel> first_outside;  // first failing sample in memory order
    double rms() const { return finite_pairs ? std::sqrt(sum_d2 / double(finite_pairs)) : 0.0; }
    double reference_rms() const { return finite_pairs ? std::sqrt(sum_b2 / double(finite_pairs)) : 0.0; }
    double relative_rms() const {
        if (sum_d2 == 0.0) return 0.0;
        return sum_b2 > 0.0 ? std::sqrt(sum_d2 / sum_b2) : std::numeric_limits<double>::infinity();
    }
};

SampleStats compare_samples(const Volume& a, const Volume& b, const Volume* mask, const Options& opt) {
    const bool per_sample = !opt.rms_rtol;
    SampleStats s;
    const std::size_t n = b.samples.size();
    for (std::size_t i = 0; i < n; ++i) {
        if (mask && mask->samples[i] == 0.0f) continue;
        ++s.compared;
        const double va = a.samples[i], vb = b.samples[i];
        bool fails = false;
        if (std::isfinite(va) && std::isfinite(vb)) {
            const double d = va - vb;
            const double ad = std::abs(d);
            ++s.finite_pairs;
            s.sum_d2 += d * d;
            s.sum_b2 += vb * vb;
            fails = per_sample && ad > opt.atol + opt.rtol * std::abs(vb);
            if (ad > s.max_abs) {
                s.max_abs = ad;
                s.worst = Voxel{i, va, vb};
                s.worst_outside = fails;
            }
        } else if (std::isnan(va) != std::isnan(vb)) {
            ++s.nan_mismatches;
            fails = true;
        } else if (!std::isnan(va) && va != vb) {
            ++s.inf_mismatches;
            fails = true;
        }
        if (fails && s.outside++ == 0) s.first_outside = Voxel{i, va, vb};
    }
    return s;
}

Index3 index_of(const Geometry& g, std::size_t linear) {
    return {linear % g.size[0], (linear / g.size[0]) % g.size[1], linear / (g.size[0] * g.size[1])};
}

Vec3 point_of(const Geometry& g, const Index3& index) {
    return g.index_to_physical({double(index[0]), double(index[1]), double(index[2])});
}

std::string where(const Geometry& g, const Voxel& v) {
    const Index3 index = index_of(g, v.linear);
    return "index (" + std::to_string(index[0]) + ", " + std::to_string(index[1]) + ", " + std::to_string(index[2]) +
           ") = point " + triple(point_of(g, index)) + " mm";
}

nlohmann::json voxel_json(const Geometry& g, const std::optional<Voxel>& v) {
    if (!v) return nullptr;
    const Index3 index = index_of(g, v->linear);
    return {{"index", index}, {"point", point_of(g, index)}, {"a", v->a}, {"b", v->b}};
}

// The samples part of the line: counts, where the largest difference is, RMS.
std::string samples_text(const SampleStats& s, const Geometry& g, const Options& opt, bool different) {
    std::string text;
    const std::size_t non_finite = s.nan_mismatches + s.inf_mismatches;
    std::vector<std::string> kinds;
    if (s.nan_mismatches) kinds.push_back(std::to_string(s.nan_mismatches) + " NaN in one only");
    if (s.inf_mismatches) kinds.push_back(std::to_string(s.inf_mismatches) + " Inf mismatch" + (s.inf_mismatches > 1 ? "es" : ""));
    if (!opt.rms_rtol && s.outside) {
        text = std::to_string(s.outside) + " of " + std::to_string(s.compared) + " samples outside |a - b| <= " + exact(opt.atol) +
               " + " + exact(opt.rtol) + " |b|";
        if (!kinds.empty()) text += " (" + join(kinds, ", ") + ")";
    } else {
        text = std::to_string(s.compared) + " samples";
        if (different && !opt.rms_rtol) text += " within the tolerance";
        if (non_finite) text += ", " + std::to_string(non_finite) + " outside (" + join(kinds, ", ") + ")";
    }
    if (s.first_outside && !s.worst_outside)
        text += ", first at " + where(g, *s.first_outside) + " (A " + value(s.first_outside->a) + ", B " + value(s.first_outside->b) + ")";
    if (s.worst) {
        text += ", max |difference| " + num(s.max_abs) + " at " + where(g, *s.worst);
        if (different) text += " (A " + value(s.worst->a) + ", B " + value(s.worst->b) + ")";
    } else if (s.finite_pairs) {
        text += ", max |difference| 0";
    }
    text += ", RMS " + num(s.rms()) + " (relative " + num(s.relative_rms());
    if (opt.rms_rtol) text += std::string(s.relative_rms() <= *opt.rms_rtol ? " <= " : " > ") + exact(*opt.rms_rtol);
    return text + ")";
}

// A - B on B's grid; 0 where the samples are equal (NaN in both, the same Inf)
// or outside the mask, NaN where exactly one is NaN.
Volume difference_volume(const Volume& a, const Volume& b, const Volume* mask) {
    Volume d(b.geometry, 0.0f);
    for (std::size_t i = 0; i < d.samples.size(); ++i) {
        if (mask && mask->samples[i] == 0.0f) continue;
        const float va = a.samples[i], vb = b.samples[i];
        const bool equal = va == vb || (std::isnan(va) && std::isnan(vb));
        d.samples[i] = equal ? 0.0f : va - vb;
    }
    return d;
}

void run(ToolContext& ctx, const Options& opt) {
    const int from_stdin = int(files::is_stdio(opt.a)) + int(files::is_stdio(opt.b)) + int(files::is_stdio(opt.mask));
    if (from_stdin > 1) throw UsageError("A, B and --mask: only one of them can be - (stdin)");
    if (!opt.diff_out.empty()) {
        if (files::is_stdio(opt.diff_out)) throw UsageError("--diff-out: cannot write to stdout, which holds the result line");
        if (!io::is_volume_path(opt.diff_out))
            throw UsageError("--diff-out: " + opt.diff_out + ": unsupported volume format '" + files::extension_of(opt.diff_out) +
                             "' (use " + io::volume_extensions_text + ")");
        std::vector<std::string> inputs{opt.a, opt.b};
        if (!opt.mask.empty()) inputs.push_back(opt.mask);
        files::check_output_path(opt.diff_out, inputs);
    }
    const io::LoadedVolume a = io::read_input(ctx, opt.a);
    const io::LoadedVolume b = io::read_input(ctx, opt.b);
    const Geometry& ga = a.volume.geometry;
    const Geometry& gb = b.volume.geometry;
    std::optional<io::LoadedVolume> mask;
    if (!opt.mask.empty()) {
        mask = io::read_input(ctx, opt.mask);
        const auto off_grid = geometry_mismatches(mask->volume.geometry, gb, opt.geometry_tol, "mask");
        if (!off_grid.empty())
            throw InputError(opt.mask, "the mask is not on B's grid: " + join(off_grid, ", "));
    }

    std::optional<ToolContext::Stage> stage;
    stage.emplace(ctx, "compare");
    std::vector<std::string> mismatches = geometry_mismatches(ga, gb, opt.geometry_tol);
    const std::size_t geometry_count = mismatches.size();
    if (!opt.ignore_metadata)
        for (auto& m : metadata_mismatches(a.volume.metadata, b.volume.metadata)) mismatches.push_back(std::move(m));
    const bool same_size = ga.size == gb.size;

    std::optional<SampleStats> stats;
    if (same_size) {
        stats = compare_samples(a.volume, b.volume, mask ? &mask->volume : nullptr, opt);
        if (stats->compared == 0) throw InputError(opt.mask, "the mask selects no voxel (every value is 0)");
    }
    const bool samples_equal = stats && (opt.rms_rtol ? stats->outside == 0 && stats->relative_rms() <= *opt.rms_rtol : stats->outside == 0);
    const bool different = !mismatches.empty() || !samples_equal;

    std::string line = "fovea-volume-compare: " + opt.a + " vs " + opt.b + ": " + (different ? "different" : "equal") + ": ";
    if (!mismatches.empty()) line += join(mismatches, ", ") + "; ";
    line += stats ? samples_text(*stats, gb, opt, different) : "samples not compared";
    std::cout << line << std::endl;

    nlohmann::json& r = ctx.report_extra();
    r["verdict"] = different ? "different" : "equal";
    r["mode"] = opt.rms_rtol ? "rms" : "per-sample";
    r["tolerances"] = {{"atol", opt.rms_rtol ? nlohmann::json(nullptr) : nlohmann::json(opt.atol)},
                       {"rtol", opt.rms_rtol ? nlohmann::json(nullptr) : nlohmann::json(opt.rtol)},
                       {"rms_rtol", opt.rms_rtol ? nlohmann::json(*opt.rms_rtol) : nlohmann::json(nullptr)},
                       {"geometry_tol", opt.geometry_tol}};
    r["geometry_mismatches"] = std::vector<std::string>(mismatches.begin(), mismatches.begin() + long(geometry_count));
    r["metadata_mismatches"] = std::vector<std::string>(mismatches.begin() + long(geometry_count), mismatches.end());
    r["metadata_checked"] = !opt.ignore_metadata;
    r["samples_compared"] = stats.has_value();
    if (stats) {
        const SampleStats& s = *stats;
        r["compared"] = s.compared;
        r["masked_out"] = gb.voxel_count() - s.compared;
        r["outside_tolerance"] = s.outside;
        r["nan_mismatches"] = s.nan_mismatches;
        r["inf_mismatches"] = s.inf_mismatches;
        r["max_abs_difference"] = s.max_abs;
        const nlohmann::json worst = voxel_json(gb, s.worst);
        r["worst_index"] = worst.is_null() ? worst : worst["index"];
        r["worst_point"] = worst.is_null() ? worst : worst["point"];
        r["worst_a"] = worst.is_null() ? worst : worst["a"];
        r["worst_b"] = worst.is_null() ? worst : worst["b"];
        r["first_outside"] = voxel_json(gb, s.first_outside);
        r["rms_difference"] = s.rms();
        r["reference_rms"] = s.reference_rms();
        r["relative_rms"] = s.relative_rms();  // null when B's RMS is 0 and A differs (infinite)
    }
    stage.reset();

    if (!opt.diff_out.empty()) {
        if (!same_size) {
            ctx.warn("--diff-out: " + opt.diff_out + " not written: A and B differ in size");
        } else {
            auto write = ctx.stage("write");
            io::write_volume_output(ctx, difference_volume(a.volume, b.volume, mask ? &mask->volume : nullptr), opt.diff_out, {});
        }
    }
    if (different) ctx.set_exit_status(exit_different, "different");
}

}  // namespace

int main(int argc, char** argv) {
    using fovea::cli::ParamRole;
    Options opt;
    fovea::cli::ParamTable params;
    params.add("A", opt.a, "The volume under test (.nrrd .nhdr .mha .mhd), or - for stdin").as(ParamRole::input).must().named("FILE");
    params.add("B", opt.b, "The reference (golden) volume, or - for stdin").as(ParamRole::input).must().named("FILE");
    params.add("atol", opt.atol, "Absolute tolerance per sample: |a - b| <= atol + rtol |b|").at_least(0);
    params.add("rtol", opt.rtol, "Relative tolerance per sample").at_least(0);
    params.add("rms-rtol", opt.rms_rtol, "Instead of the per-sample tolerances: RMS(a - b) / RMS(b) <= Q").at_least(0).named("Q");
    params.add("geometry-tol", opt.geometry_tol, "Relative tolerance on spacing, origin and direction (sizes must match exactly)")
        .at_least(0);
    params.add("mask", opt.mask, "Compare only where this volume (on B's grid) is not 0").named("M");
    params.add("ignore-metadata", opt.ignore_metadata, "Do not require B's fovea_* metadata keys to be present and equal in A");
    params.add("diff-out", opt.diff_out, "Write A - B (float32, B's geometry; 0 outside the mask) to this volume file").named("FILE");
    const fovea::ToolInfo info{
        "fovea-volume-compare", "Compare a volume A with a reference B (a golden file) within tolerances",
        "Prints one line: equal or different, the number of samples compared and outside the tolerance, the largest "
        "|difference| with its index and physical point (B's geometry), the RMS difference and its ratio to RMS(B). "
        "Sizes must match exactly, spacing/origin/direction to --geometry-tol; B's fovea_* metadata must be in A "
        "(unless --ignore-metadata). NaN in both at a voxel counts as equal, NaN in one only as a difference; "
        "infinities are equal when they are the same. --diff-out holds A - B, 0 where the samples are equal "
        "and outside the mask, NaN where only one is NaN. With --report -, the JSON report follows the line on stdout. "
        "Exit status: 0 equal (within the tolerances), 3 different (samples, geometry or metadata), 1 bad input or "
        "failed run (an unreadable file, a mask on another grid), 2 usage error.",
        false};
    return fovea::run_tool(argc, argv, info, params, [&](fovea::ToolContext& ctx) {
        if (params.was_set("rms-rtol") && (params.was_set("atol") || params.was_set("rtol")))
            throw fovea::UsageError("--rms-rtol replaces the per-sample tolerances: give it or --atol/--rtol, not both");
        run(ctx, opt);
    });
}
