// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/gradient_shade_step.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "libfvr/projection.hpp"
#include "libresample/output_grid.hpp"
#include "libresample/parallel_for.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/nan_policy.hpp"
#include "tools/volume_io/vector_volume_io.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea {
namespace {

using gradient::EstimatorKind;
using gradient::EstimatorSpec;

const ToolInfo gradient_shade_info{
    "gradient-shade", "Gradients by derivative filters [BLM], shaded iso-surface renderings and filter responses",
    "Gradients (per mm, honouring spacing and direction) at any position: central or intermediate differences "
    "interpolated trilinearly, the derivative of the Keys cubic (--a) or of the prefiltered cubic B-spline, the "
    "truncated derivative of sinc on the grid (--width), Goss's Kaiser-windowed filter (--alpha), both then "
    "interpolated trilinearly, or exact i*omega by FFT (spectral, mirror or periodic). -o renders the first iso-surface hit along parallel rays (the views of fvr-project), "
    "normals from the estimator, Lambert + Phong; --compare puts several estimators side by side.",
    true};

// Lambert + Phong constants: a dim ambient term so that unlit surface stays distinguishable from
// the background (0), diffuse and a moderate highlight that shows the normals' smoothness.
constexpr double ambient = 0.1, diffuse = 0.65, specular = 0.25, shininess = 24.0;

std::string number_text(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

// ---- 5x7 bitmap font for the panel labels (rows top to bottom, bit 4 = left column) ----
struct Glyph {
    char c;
    std::array<unsigned char, 7> rows;
};
const Glyph font[] = {
    {'A', {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}}, {'B', {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E}},
    {'C', {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}}, {'D', {0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C}},
    {'E', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}}, {'F', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10}},
    {'G', {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}}, {'H', {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'I', {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}}, {'J', {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C}},
    {'K', {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}}, {'L', {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F}},
    {'M', {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}}, {'N', {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11}},
    {'O', {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}}, {'P', {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10}},
    {'Q', {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}}, {'R', {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11}},
    {'S', {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}}, {'T', {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04}},
    {'U', {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}}, {'V', {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04}},
    {'W', {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}}, {'X', {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11}},
    {'Y', {0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04}}, {'Z', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}},
    {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}}, {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}}, {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
    {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}}, {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
    {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}}, {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}}, {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
    {'-', {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00}}, {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C}},
    {'=', {0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00}}, {':', {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00}},
    {',', {0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08}}, {' ', {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00}},
    {'+', {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00}}, {'/', {0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00}},
    {'?', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04}},
};
const Glyph& glyph(char c) {
    const char up = char(std::toupper(static_cast<unsigned char>(c)));
    for (const Glyph& g : font)
        if (g.c == up) return g;
    return font[sizeof font / sizeof font[0] - 1];
}

// Draws `text` with its top-left corner at (x0, y0), clipped to columns below x_end.
void draw_text(Volume& image, const std::string& text, std::size_t x0, std::size_t y0, std::size_t x_end, std::size_t scale,
               float value) {
    const std::size_t nx = std::min(x_end, image.geometry.size[0]), ny = image.geometry.size[1];
    for (std::size_t c = 0; c < text.size(); ++c) {
        const Glyph& g = glyph(text[c]);
        for (std::size_t row = 0; row < 7; ++row)
            for (std::size_t col = 0; col < 5; ++col) {
                if (!((g.rows[row] >> (4 - col)) & 1)) continue;
                for (std::size_t sy = 0; sy < scale; ++sy)
                    for (std::size_t sx = 0; sx < scale; ++sx) {
                        const std::size_t x = x0 + (c * 6 + col) * scale + sx, y = y0 + row * scale + sy;
                        if (x < nx && y < ny) image.at(x, y, 0) = value;
                    }
            }
    }
}

EstimatorSpec unchecked_spec(EstimatorKind kind, const GradientShadeOptions& opt) {
    return {kind, opt.a, opt.width, opt.alpha,
            opt.spectral_boundary == "periodic" ? gradient::SpectralBoundary::periodic : gradient::SpectralBoundary::mirror};
}

EstimatorSpec spec_from(EstimatorKind kind, const GradientShadeOptions& opt) {
    const EstimatorSpec spec = unchecked_spec(kind, opt);
    try {
        gradient::check_spec(spec);
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--estimator: ") + e.what());
    }
    return spec;
}

Geometry target_grid(ToolContext* ctx, const GradientShadeOptions& opt, const Geometry& input) {
    if (!opt.like.empty()) {
        const io::VolumeFileInfo like = io::read_volume_info(opt.like);
        if (ctx) ctx->record_input(opt.like, like.geometry);
        return like.geometry;
    }
    if (!opt.spacing.empty()) {
        GridRequest request;
        request.spacing = opt.spacing;
        try {
            return plan_output_grid(input, request).output;
        } catch (const std::invalid_argument& e) {
            throw UsageError(std::string("--spacing: ") + e.what());
        }
    }
    return input;
}

Detector render_detector(const GradientShadeOptions& opt, const Geometry& g) {
    std::optional<std::size_t> width, height;
    if (!opt.detector.empty()) {
        width = std::size_t(opt.detector[0]);
        height = std::size_t(opt.detector.size() > 1 ? opt.detector[1] : opt.detector[0]);
    }
    try {
        return default_detector(g, view_direction(opt.view[0], opt.view[1]), std::nullopt, width, height, opt.pixel);
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--view/--detector/--pixel: ") + e.what());
    }
}

}  // namespace

void add_gradient_shade_params(cli::ParamTable& params, GradientShadeOptions& opt) {
    using cli::ParamRole;
    params.add("input", opt.input, "Input volume (.nrrd .nhdr .mha .mhd) or - for stdin").as(ParamRole::input).must();
    params.add("output", opt.output,
               "Shaded iso-surface rendering (.png .tif .exr; shades 0..1 map to black..white unless --window), or a "
               "volume file keeping the shades and the detector geometry (needs --iso)")
        .as(ParamRole::output);
    params.add("gradient-out", opt.gradient_out, "Gradient volume: 3 float components per voxel, per mm (NRRD/MetaImage)")
        .named("FILE");
    params.add("magnitude-out", opt.magnitude_out, "Gradient magnitude volume, per mm").named("FILE");
    params.add("response-out", opt.response_out,
               "CSV of |H(omega)| of every estimator (and --compare's) vs the ideal omega: continuous and sampled at "
               "offsets 0, 0.2, 0.4, 0.5 ([BLM] Figs. 7-10)")
        .named("FILE.csv");
    params.add("estimator", opt.estimator, "Gradient estimator").one_of(gradient::estimator_names());
    params.add("a", opt.a, "cubic-deriv: Keys parameter (-0.5 general use and the only value that reproduces ramps; -1.5 near the "
               "truncated ideal, -2 keeps more high frequencies and aliases more [BLM])");
    params.add("width", opt.width, "ideal-trunc: support of the truncated derivative of sinc on the grid, 4, 6 or 10 samples (taps |p| <= width/2, the ends at half weight)");
    params.add("alpha", opt.alpha, "goss: Kaiser window parameter").at_least(0.0);
    params.add("spectral-boundary", opt.spectral_boundary,
               "spectral: mirror each beam (non-periodic data) or take it as periodic (exact for data periodic on the grid)")
        .one_of({"mirror", "periodic"});
    params.add("like", opt.like, "Gradient volumes on the grid of this volume (any direction)").named("REF");
    params.add("spacing", opt.spacing, "Gradient volumes at this spacing (mm), centred on the input's field of view")
        .list_of({1, 3})
        .named("S|SX,SY,SZ")
        .at_least(1e-6);
    params.add("iso", opt.iso, "-o: iso-value of the surface (in the input's stored units)");
    params.add("view", opt.view, "-o: azimuth,elevation in degrees, as fvr-project (0,0 frontal; 90,0 lateral)")
        .list_of({2})
        .named("AZ,EL");
    params.add("light", opt.light, "-o: light direction as azimuth,elevation [default: from the viewer]").list_of({2}).named("AZ,EL");
    params.add("detector", opt.detector, "-o: image size in pixels [default: covers the volume's diagonal]")
        .list_of({1, 2})
        .named("W[,H]")
        .at_least(1);
    params.add("pixel", opt.pixel, "-o: pixel size in mm [default: the smallest spacing]").named("MM");
    params.add("step", opt.step, "-o: ray step in voxels (of the smallest spacing) before the hit is refined")
        .at_least(0.01)
        .at_most(2.0);
    params.add("compare", opt.compare,
               "-o: estimators side by side with labels, NAME[:PARAM],... (PARAM: a, width or alpha), e.g. "
               "central,cubic-deriv:-0.5,cubic-deriv:-2; --response-out adds them to the table")
        .named("LIST");
    add_nan_param(params, opt.nan);
    io::add_volume_output_params(params, opt.volume_out);
    io::add_image_output_params(params, opt.image_out);
}

EstimatorSpec estimator_spec(const GradientShadeOptions& opt) {
    return spec_from(gradient::parse_estimator_kind(opt.estimator), opt);
}

std::vector<EstimatorSpec> compare_specs(const GradientShadeOptions& opt) {
    std::vector<EstimatorSpec> specs;
    std::stringstream list(opt.compare);
    std::string item;
    while (std::getline(list, item, ',')) {
        const auto colon = item.find(':');
        const std::string name = item.substr(0, colon);
        EstimatorKind kind;
        try {
            kind = gradient::parse_estimator_kind(name);
        } catch (const std::invalid_argument& e) {
            throw UsageError(std::string("--compare: ") + e.what());
        }
        GradientShadeOptions o = opt;
        if (colon != std::string::npos) {
            const std::string text = item.substr(colon + 1);
            char* end = nullptr;
            const double value = std::strtod(text.c_str(), &end);
            if (text.empty() || *end != '\0' || !std::isfinite(value))
                throw UsageError("--compare: '" + item + "': the parameter is not a number");
            if (kind == EstimatorKind::cubic_deriv) o.a = value;
            else if (kind == EstimatorKind::ideal_trunc) o.width = std::abs(value) <= 1000.0 ? int(value) : -1;
            else if (kind == EstimatorKind::goss) o.alpha = value;
            else throw UsageError("--compare: '" + item + "': " + name + " takes no parameter");
            if (kind == EstimatorKind::ideal_trunc && value != double(o.width))
                throw UsageError("--compare: '" + item + "': the width must be 4, 6 or 10");
        }
        try {
            const EstimatorSpec spec = unchecked_spec(kind, o);
            gradient::check_spec(spec);
            specs.push_back(spec);
        } catch (const std::invalid_argument& e) {
            throw UsageError("--compare: '" + item + "': " + e.what());
        }
    }
    if (specs.empty()) throw UsageError("--compare: no estimator named");
    return specs;
}

gradient::GridGradient compute_gradient(ToolContext& ctx, const GradientShadeOptions& opt, const Volume& input, bool vectors,
                                        bool magnitude) {
    const EstimatorSpec spec = estimator_spec(opt);
    const Geometry grid = target_grid(&ctx, opt, input.geometry);
    const gradient::GradientField field = [&] {
        auto stage = ctx.stage("prepare " + gradient::estimator_label(spec));
        return gradient::GradientField(input, spec, &ctx.plans(1), ctx.threads());
    }();
    auto stage = ctx.stage("gradient");
    return gradient::gradient_on_grid(field, grid, {vectors, magnitude}, ctx.threads());
}

Volume render_iso_surface(const gradient::GradientField& field, const Detector& det, double iso, const Vec3& light_direction,
                          double step_voxels, int threads) {
    const Geometry& g = field.geometry();
    Volume image(det.geometry());
    const Vec3 d = normalized(det.direction);
    const Vec3 toward_light = -1.0 * normalized(light_direction);
    const Vec3 toward_viewer = -1.0 * d;
    // Index coordinates are affine in physical ones: q(t) = q0 + t dq along P + t d (t in mm).
    const Vec3 dq = g.physical_to_index(g.origin + d) - g.physical_to_index(g.origin);
    const double step_mm = step_voxels * std::min({g.spacing[0], g.spacing[1], g.spacing[2]});
    parallel_for(det.height, threads, [&](std::size_t j) {
        for (std::size_t i = 0; i < det.width; ++i) {
            const Vec3 q0 = g.physical_to_index(det.pixel_position(double(i), double(j)));
            // Slabs of the box [0, n-1] on every index axis.
            double t_enter = -std::numeric_limits<double>::infinity(), t_exit = std::numeric_limits<double>::infinity();
            bool miss = false;
            for (int a = 0; a < 3 && !miss; ++a) {
                const double hi = double(g.size[a] - 1);
                if (std::abs(dq[a]) < 1e-12) {
                    miss = q0[a] < 0.0 || q0[a] > hi;
                    continue;
                }
                double t0 = (0.0 - q0[a]) / dq[a], t1 = (hi - q0[a]) / dq[a];
                if (t0 > t1) std::swap(t0, t1);
                t_enter = std::max(t_enter, t0);
                t_exit = std::min(t_exit, t1);
            }
            if (miss || !(t_enter <= t_exit)) continue;
            auto at = [&](double t) { return q0 + t * dq; };
            auto level = [&](double t) { return field.trilinear_at_index(at(t)) - iso; };
            double t = t_enter, previous = level(t);
            bool hit = false;
            while (t < t_exit && !hit) {
                const double t_next = std::min(t + step_mm, t_exit);
                const double current = level(t_next);
                if (previous < 0.0 && current >= 0.0) {
                    // Bisection to 2^-20 of the step, then the secant inside the last bracket.
                    double lo = t, hi = t_next, f_lo = previous, f_hi = current;
                    for (int k = 0; k < 20; ++k) {
                        const double mid = 0.5 * (lo + hi), f_mid = level(mid);
                        if (f_mid < 0.0) lo = mid, f_lo = f_mid;
                        else hi = mid, f_hi = f_mid;
                    }
                    const double t_hit = f_hi > f_lo ? lo + (hi - lo) * (-f_lo) / (f_hi - f_lo) : hi;
                    const Vec3 gradient = field.to_physical(field.at_index(at(t_hit)).gradient);
                    const double length = norm(gradient);
                    const Vec3 n = length > 0.0 ? (-1.0 / length) * gradient : toward_viewer;
                    const double lambert = dot(n, toward_light);
                    double shade = ambient + diffuse * std::max(0.0, lambert);
                    if (lambert > 0.0) {
                        const Vec3 reflected = (2.0 * lambert) * n - toward_light;
                        shade += specular * std::pow(std::max(0.0, dot(reflected, toward_viewer)), shininess);
                    }
                    image.at(i, j, 0) = float(std::clamp(shade, 0.0, 1.0));
                    hit = true;
                }
                previous = current;
                t = t_next;
            }
        }
    });
    return image;
}

Volume render_comparison(ToolContext& ctx, const GradientShadeOptions& opt, const Volume& input,
                         const std::vector<EstimatorSpec>& specs) {
    const Geometry& g = input.geometry;
    for (int a = 0; a < 3; ++a)
        if (g.size[a] < 2) throw InputError(opt.input, "rendering needs at least 2 samples along every axis");
    const Detector det = render_detector(opt, g);
    const Vec3 light = opt.light.empty() ? det.direction : view_direction(opt.light[0], opt.light[1]);
    std::vector<Volume> panels;
    for (const EstimatorSpec& spec : specs) {
        const std::string label = gradient::estimator_label(spec);
        const gradient::GradientField field = [&] {
            auto stage = ctx.stage("prepare " + label);
            return gradient::GradientField(input, spec, &ctx.plans(1), ctx.threads());
        }();
        auto stage = ctx.stage("render " + label);
        panels.push_back(render_iso_surface(field, det, *opt.iso, light, opt.step, ctx.threads()));
    }
    Volume result;
    if (opt.compare.empty()) {
        result = std::move(panels[0]);
    } else {
        // Panels left to right under a label strip; panel 0 keeps the detector's geometry.
        const std::size_t w = det.width, h = det.height, gap = 2;
        // Labels wrap at spaces when a panel is narrower than the label (6 px per character).
        const std::size_t scale = w >= 240 ? 2 : 1;
        std::vector<std::vector<std::string>> lines;
        std::size_t line_count = 1;
        for (const EstimatorSpec& spec : specs) {
            const std::string label = gradient::estimator_label(spec);
            std::vector<std::string> l{label};
            if (label.size() * 6 * scale > w && label.find(' ') != std::string::npos)
                l = {label.substr(0, label.find(' ')), label.substr(label.find(' ') + 1)};
            line_count = std::max(line_count, l.size());
            lines.push_back(l);
        }
        const std::size_t strip = (9 * line_count + 1) * scale;
        Geometry geometry = det.geometry();
        geometry.size = {panels.size() * w + (panels.size() - 1) * gap, h + strip, 1};
        geometry.origin = geometry.origin - (double(strip) * det.pixel_mm) * det.axis_y;
        result = Volume(geometry);
        std::string labels;
        for (std::size_t p = 0; p < panels.size(); ++p) {
            const std::size_t x0 = p * (w + gap);
            for (std::size_t j = 0; j < h; ++j)
                for (std::size_t i = 0; i < w; ++i) result.at(x0 + i, j + strip, 0) = panels[p].at(i, j, 0);
            for (std::size_t l = 0; l < lines[p].size(); ++l)
                draw_text(result, lines[p][l], x0 + scale, (1 + 9 * l) * scale, x0 + w, scale, 1.0f);
            labels += (labels.empty() ? "" : ";") + gradient::estimator_label(specs[p]);
        }
        result.metadata["fovea_panels"] = labels;
        result.metadata["fovea_panel_layout"] = "left to right, " + std::to_string(gap) + " px apart, under a " +
                                                std::to_string(strip) + " px label strip; panel 0 has the detector geometry";
    }
    result.metadata["fovea_iso"] = number_text(*opt.iso);
    result.metadata["fovea_view"] = number_text(opt.view[0]) + "," + number_text(opt.view[1]);
    result.metadata["fovea_direction"] = number_text(det.direction[0]) + "," + number_text(det.direction[1]) + "," +
                                         number_text(det.direction[2]);
    if (opt.compare.empty()) result.metadata["fovea_estimator"] = gradient::estimator_label(specs[0]);
    return result;
}

std::string response_csv(const std::vector<EstimatorSpec>& specs, int rows) {
    constexpr double pi = std::numbers::pi;
    const double offsets[] = {0.0, 0.2, 0.4, 0.5};
    std::ostringstream csv;
    csv << "omega,ideal";
    for (const EstimatorSpec& s : specs) {
        const std::string label = gradient::estimator_label(s);
        csv << "," << label << " continuous";
        for (double t : offsets) csv << "," << label << " t=" << t;
    }
    csv << "\n";
    char buf[32];
    for (int r = 0; r < rows; ++r) {
        const double w = 2.0 * pi * r / (rows - 1);
        std::snprintf(buf, sizeof buf, "%.6f,%.6f", w, w < pi ? w : 0.0);
        csv << buf;
        for (const EstimatorSpec& s : specs) {
            std::snprintf(buf, sizeof buf, ",%.6f", gradient::continuous_response(s, w));
            csv << buf;
            for (double t : offsets) {
                std::snprintf(buf, sizeof buf, ",%.6f", gradient::sampled_response(s, w, t));
                csv << buf;
            }
        }
        csv << "\n";
    }
    return csv.str();
}

// ---- The step ----

GradientShadeStep::GradientShadeStep() { add_gradient_shade_params(params_, opt_); }

const ToolInfo& GradientShadeStep::info() const { return gradient_shade_info; }

void GradientShadeStep::check(const std::string& output, const std::vector<std::string>& keep) const {
    const GradientShadeOptions& opt = opt_;
    estimator_spec(opt);
    if (!opt.compare.empty()) compare_specs(opt);
    if (output.empty() && opt.gradient_out.empty() && opt.magnitude_out.empty() && opt.response_out.empty())
        throw UsageError("give at least one output: -o, --gradient-out, --magnitude-out or --response-out");
    if (!output.empty() && !opt.iso) throw UsageError("--iso: the iso-value is required to render with -o");
    if (output.empty() && opt.iso) throw UsageError("--iso: applies to the rendering, which needs -o");
    if (output.empty() && opt.response_out.empty() && !opt.compare.empty())
        throw UsageError("--compare: applies to the rendering (-o) and the response table (--response-out)");
    if (!opt.like.empty() && !opt.spacing.empty()) throw UsageError("--like and --spacing: give one of them");
    if (opt.iso && !std::isfinite(*opt.iso)) throw UsageError("--iso: must be a finite number");
    std::vector<std::string> inputs = keep;
    if (!opt.like.empty()) inputs.push_back(opt.like);
    std::vector<std::string> outputs;
    for (const std::string* path : {&output, &opt.gradient_out, &opt.magnitude_out, &opt.response_out}) {
        if (path->empty()) continue;
        if (std::find(outputs.begin(), outputs.end(), *path) != outputs.end())
            throw UsageError(*path + ": named for two outputs");
        outputs.push_back(*path);
        files::check_output_path(*path, inputs);
    }
    if (!opt.gradient_out.empty() && (!io::is_volume_path(opt.gradient_out) || io::nifti_path(opt.gradient_out)))
        throw UsageError(opt.gradient_out + ": unsupported volume format '" + files::extension_of(opt.gradient_out) +
                         "' for a vector volume (use .nrrd, .nhdr, .mha or .mhd)");
    if (!opt.magnitude_out.empty() && !io::is_volume_path(opt.magnitude_out))
        throw UsageError(opt.magnitude_out + ": unsupported volume format '" + files::extension_of(opt.magnitude_out) + "' (use " +
                         io::volume_extensions_text + ")");
    if (!output.empty()) io::check_image_or_volume_path(output);
}

// Input, the estimator's own copies (bspline3 coefficients: 1; spectral: 3 gradient volumes and
// two half spectra of 8 bytes per complex ~ 2 x 4 bytes per voxel each) and the outputs.
Step::Estimate GradientShadeStep::estimate(const Geometry& input) const {
    const double n = double(input.voxel_count());
    double bytes = 4.0 * n;
    if (opt_.estimator == "bspline3-deriv") bytes += 4.0 * n;
    if (opt_.estimator == "spectral") bytes += 12.0 * n + 16.0 * n;
    const Geometry grid = target_grid(nullptr, opt_, input);
    const double m = double(grid.voxel_count());
    if (!opt_.gradient_out.empty()) bytes += 12.0 * m;
    if (!opt_.magnitude_out.empty()) bytes += 4.0 * m;
    return {bytes, opt_.magnitude_out.empty() ? input : grid};
}

// Everything is computed before the first output is written, so a failure (bad input for the
// rendering, say) leaves none of the outputs behind; each write is atomic.
std::vector<std::string> GradientShadeStep::planned_outputs(const std::string& output) const {
    std::vector<std::string> out;
    for (const std::string* path : {&output, &opt_.gradient_out, &opt_.magnitude_out, &opt_.response_out})
        if (!path->empty()) out.push_back(*path);
    return out;
}

Volume GradientShadeStep::run(ToolContext& ctx, Volume input, const std::string& input_name, const std::string& output) {
    const GradientShadeOptions& opt = opt_;
    apply_nan_policy(ctx, input, input_name, opt.nan);
    const EstimatorSpec spec = estimator_spec(opt);
    const std::string label = gradient::estimator_label(spec);

    std::string table;
    if (!opt.response_out.empty()) {
        std::vector<EstimatorSpec> specs;
        for (const auto& name : gradient::estimator_names()) specs.push_back(spec_from(gradient::parse_estimator_kind(name), opt));
        if (!opt.compare.empty())
            for (const EstimatorSpec& s : compare_specs(opt))
                if (std::none_of(specs.begin(), specs.end(), [&](const EstimatorSpec& o) {
                        return gradient::estimator_label(o) == gradient::estimator_label(s);
                    }))
                    specs.push_back(s);
        auto stage = ctx.stage("responses");
        table = response_csv(specs, 257);
    }
    gradient::GridGradient g;
    if (!opt.gradient_out.empty() || !opt.magnitude_out.empty())
        g = compute_gradient(ctx, opt, input, !opt.gradient_out.empty(), !opt.magnitude_out.empty());
    Volume image;
    if (!output.empty()) {
        const std::vector<EstimatorSpec> specs = opt.compare.empty() ? std::vector<EstimatorSpec>{spec} : compare_specs(opt);
        image = render_comparison(ctx, opt, input, specs);
    }

    auto stage = ctx.stage("write");
    if (!opt.response_out.empty()) {
        files::write_text_atomic(opt.response_out, table);
        ctx.report_extra()["response_out"] = opt.response_out;
    }
    if (!opt.gradient_out.empty()) {
        io::VectorVolume vectors{g.geometry, std::move(g.vectors), input.metadata};
        io::drop_slice_thickness(vectors.metadata);  // a derived volume, maybe on another grid (--like, --spacing)
        vectors.metadata["fovea_gradient_estimator"] = label;
        vectors.metadata["fovea_gradient_units"] = "input units per mm, physical (LPS) components";
        io::write_vector_volume(vectors, opt.gradient_out, io::WriteOptions{io::PixelType::float32, opt.volume_out.compress.on, opt.volume_out.compress.level, ctx.threads()}, ctx.provenance());
        ctx.record_output(opt.gradient_out, g.geometry);
    }
    if (!opt.magnitude_out.empty()) {
        g.magnitude.metadata = input.metadata;
        io::drop_slice_thickness(g.magnitude.metadata);
        g.magnitude.metadata["fovea_gradient_estimator"] = label;
        g.magnitude.metadata["fovea_gradient_units"] = "input units per mm";
        io::write_volume_output(ctx, g.magnitude, opt.magnitude_out, opt.volume_out);
    }
    if (!output.empty()) {
        io::ImageOutputOptions image_out = opt.image_out;
        if (image_out.window.empty()) image_out.window = {0.5, 1.0};  // shades lie in [0, 1]
        io::write_image_or_volume(ctx, image, output, opt.volume_out, image_out);
        return image;
    }
    if (!opt.magnitude_out.empty()) return std::move(g.magnitude);
    return input;
}

}  // namespace fovea
