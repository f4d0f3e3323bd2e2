// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/label_map.hpp"

#include <cmath>
#include <stdexcept>

#include "libresample/label_resample.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea {

const char* const label_map_help =
    "The input is a label map: each label's signed distance is interpolated (--method; auto: bspline3) and each "
    "output voxel takes the nearest label; the output holds only the input's labels, in its integer type";
const char* const label_map_default_method = "bspline3";

namespace {

bool is_integer_type(io::PixelType t) { return t != io::PixelType::float32 && t != io::PixelType::float64; }

std::string smallest_type(std::int64_t lo, std::int64_t hi) {
    if (lo >= 0 && hi <= 255) return "uint8";
    if (lo >= -128 && hi <= 127) return "int8";
    if (lo >= 0 && hi <= 65535) return "uint16";
    if (lo >= -32768 && hi <= 32767) return "int16";
    return "int32";
}

}  // namespace

LabelMapResult resample_label_map(ToolContext& ctx, const Volume& input, const std::string& input_name,
                                  const std::function<Volume(const Volume&)>& resample, const std::string& method) {
    LabelResampleResult r = [&] {
        auto stage = ctx.stage("resample");
        try {
            return resample_labels(input, resample);
        } catch (const std::invalid_argument& e) {
            throw InputError(input_name, std::string("--labels: ") + e.what());
        }
    }();
    LabelMapResult out{std::move(r.volume), smallest_type(r.labels.front().label, r.labels.back().label)};
    if (io::is_volume_path(input_name) && !files::is_stdio(input_name)) {
        const io::VolumeFileInfo info = io::read_volume_info(input_name);
        if (is_integer_type(info.pixel_type)) out.type = io::pixel_type_name(info.pixel_type);
    }
    const Vec3& si = input.geometry.spacing;
    const Vec3& so = out.volume.geometry.spacing;
    nlohmann::json labels = nlohmann::json::array();
    for (const LabelCount& c : r.labels) {
        const double before = double(c.input_voxels) * si[0] * si[1] * si[2];
        const double after = double(c.output_voxels) * so[0] * so[1] * so[2];
        labels.push_back({{"label", c.label}, {"input_mm3", before}, {"output_mm3", after},
                          {"volume_ratio", before > 0 ? after / before : 0.0}});
    }
    ctx.report_extra()["labels"] = {{"method", method}, {"type", out.type}, {"volumes", labels}};
    return out;
}

}  // namespace fovea
