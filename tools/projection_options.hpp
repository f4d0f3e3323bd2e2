// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// The view, detector and spectrum options that fvr-project and
// wavelet-preview share: declared once (same names, same help, same JSON
// keys), with the steps both tools take from them.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "libfvr/projection.hpp"
#include "tools/common/params.hpp"
#include "tools/common/tool.hpp"

namespace fovea {

struct ProjectionOptions {
    std::vector<double> direction, view, up;
    std::vector<int> detector;
    std::optional<double> pixel;
    // Defaults from the head-phantom measurements (docs/benchmarks_fvr.md, docs/methods.md 4.4):
    // pad 0.5 with premultiplication along the interpolated axes is within 4 % of the exact-slice
    // floor at 128^3 and 256^3 on axis and oblique views, at the per-view cost of pad 0.2.
    double pad = 0.5;
    std::string interp = "bspline3";
    double oversample = 2.0;
    std::string premultiply = "auto";
    bool keep_outside = false;
    double offset = 0.0;
    std::optional<double> clamp_below;  // applied before the offset
    std::string spectrum_cache;
    std::string spectrum_encoding = "float";
};

void add_projection_params(cli::ParamTable& table, ProjectionOptions& options);

// The first view's ray direction and up vector; checks them (UsageError) before any work.
struct ViewRequest {
    Vec3 direction;
    std::optional<Vec3> up;
    std::optional<std::size_t> width, height;
};
ViewRequest view_request(const ProjectionOptions& options);

// The detector for a direction on this volume (default_detector with the options' sizes).
Detector view_detector(const Geometry& g, const ViewRequest& view, const Vec3& direction, std::optional<Vec3> up,
                       const ProjectionOptions& options);

// Applies --clamp-below, then --offset, and warns when the volume's border is then far from 0, with advice
// that fits the data: a CT in HU, a CT's padding outside its scan circle, an offset that made it so, or a
// border that holds signal (MR).
void prepare_volume(ToolContext& ctx, Volume& v, const ProjectionOptions& options, const std::string& file);

// The index axes to premultiply for these views: --premultiply on: all; off: none; auto: those
// along which no view samples on whole bins (whole_bin_axes), where premultiplying would
// brighten what was never attenuated.
std::array<bool, 3> premultiplied_axes(const Geometry& g, const ProjectionOptions& options, const std::vector<Detector>& views);

// The shared slice grid of a view (slice_grid with the options' oversampling).
SliceGrid view_slice_grid(const Geometry& g, const Detector& detector, const ProjectionOptions& options);

// Sets the pixels whose rays miss the volume to 0 unless --keep-outside (both tools, every image).
void apply_outside_policy(Volume& image, const Detector& detector, const Geometry& volume, const ProjectionOptions& options);

// The padded half spectrum: an earlier pipeline step's when it was made from the same samples, geometry
// and spectrum options (ctx.shared_memo(), pipelines only); else from --spectrum-cache when it holds this volume's; else
// computed (and stored there). Left in the shared memo for the steps after this one.
// `views`: the detectors it will serve (they choose the premultiplied axes).
std::shared_ptr<const VolumeSpectrum> volume_spectrum(ToolContext& ctx, const Volume& v, const ProjectionOptions& options,
                                                      const std::vector<Detector>& views);

}  // namespace fovea
