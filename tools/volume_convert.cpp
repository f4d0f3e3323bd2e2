// SPDX-License-Identifier: GPL-3.0-or-later
// volume-convert: between NRRD, NHDR, MHA, MHD and pipes, geometry exact.
#include <cmath>

#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/memory_budget.hpp"
#include "tools/common/nan_policy.hpp"
#include "tools/common/tool.hpp"
#include "tools/volume_io/vector_volume_io.hpp"
#include "tools/volume_io/volume_io.hpp"
#include "tools/volume_io/volume_outputs.hpp"

namespace {

struct Options {
    std::string input, output;
    fovea::io::VolumeOutputOptions out;
    std::string nan = "propagate";  // a converter keeps the values it is given
    std::string max_memory;
    std::string component;  // of a vector volume: 0, 1, 2 or magnitude; empty: the vectors as they are
};

// One component of a vector volume, or the vectors' length, as a scalar volume on its grid.
fovea::Volume scalar_from_vectors(const fovea::io::VectorVolume& v, const std::string& component) {
    fovea::Volume out(v.geometry);
    out.metadata = v.metadata;
    const std::size_t n = v.geometry.voxel_count();
    const float* c = v.components.data();
    if (component == "magnitude") {
        for (std::size_t i = 0; i < n; ++i)
            out.samples[i] = std::sqrt(c[3 * i] * c[3 * i] + c[3 * i + 1] * c[3 * i + 1] + c[3 * i + 2] * c[3 * i + 2]);
    } else {
        const std::size_t k = std::size_t(component[0] - '0');
        for (std::size_t i = 0; i < n; ++i) out.samples[i] = c[3 * i + k];
    }
    out.metadata["fovea_component"] = component;
    return out;
}

// From the header, before any data is read: what the process holds, the samples as float, and the
// writer's encoding buffers (under a quarter of them: docs/benchmarks_io.md's memory table).
void refuse_over_budget(fovea::ToolContext& ctx, const Options& opt, double sample_bytes) {
    using namespace fovea;
    const double budget = opt.max_memory.empty() ? physical_memory_bytes() : parse_memory_size(opt.max_memory, "--max-memory");
    const double estimate = resident_memory_bytes() + 1.25 * sample_bytes;
    ctx.report_extra()["memory_estimate_mib"] = mib_rounded_up(estimate);
    if (estimate > budget)
        throw InputError(opt.input, "estimated peak memory " + mib_text(estimate) + " exceeds --max-memory " + mib_text(budget));
}

// A vector volume: written as vectors (another format), or one component / the length as scalars.
void convert_vectors(fovea::ToolContext& ctx, const Options& opt, const fovea::io::VolumeFileInfo& header) {
    using namespace fovea;
    refuse_over_budget(ctx, opt, 3.0 * double(header.geometry.voxel_count()) * sizeof(float));
    const io::VectorVolume vectors = [&] {
        auto stage = ctx.stage("read");
        return io::read_vector_volume(opt.input);
    }();
    ctx.record_input(opt.input, vectors.geometry, header.geometry_source);
    if (opt.component.empty()) {
        if (opt.out.type != "input" && opt.out.type != "float")
            throw UsageError("--type: vector volumes are written as float (--component takes a scalar from them)");
        auto stage = ctx.stage("write");
        io::write_vector_volume(vectors, opt.output, io::WriteOptions{io::PixelType::float32, opt.out.compress.on,
                                                                      opt.out.compress.level, ctx.threads()});
        ctx.record_output(opt.output, vectors.geometry);
        return;
    }
    Volume scalars = scalar_from_vectors(vectors, opt.component);
    apply_nan_policy(ctx, scalars, opt.input, opt.nan);
    io::VolumeOutputOptions out = opt.out;
    if (out.type == "input") out.type = "float";
    auto stage = ctx.stage("write");
    io::write_volume_output(ctx, scalars, opt.output, out);
}

void run(fovea::ToolContext& ctx, const Options& opt) {
    using namespace fovea;
    files::check_output_path(opt.output, {opt.input});
    if (!io::is_volume_path(opt.output))
        throw UsageError(opt.output + ": unsupported volume format '" + files::extension_of(opt.output) +
                         "' (use " + io::volume_extensions_text + ")");
    const io::VolumeFileInfo header = files::is_stdio(opt.input) ? io::VolumeFileInfo{} : io::read_volume_info(opt.input, true);
    if (header.components == 3) return convert_vectors(ctx, opt, header);
    if (!opt.component.empty()) throw InputError(opt.input, "--component: the volume holds scalars, not vectors");
    // stdin's size is known only once spooled: read_volume checks its samples against the budget then.
    if (!files::is_stdio(opt.input)) refuse_over_budget(ctx, opt, double(header.geometry.voxel_count()) * sizeof(float));
    io::LoadedVolume loaded = io::read_input(ctx, opt.input);
    apply_nan_policy(ctx, loaded.volume, opt.input, opt.nan);
    ctx.report_extra()["source_pixel_type"] = io::pixel_type_name(loaded.info.pixel_type);
    io::VolumeOutputOptions out = opt.out;
    out.type = io::resolve_input_type(ctx, out.type, loaded.info.pixel_type, opt.input);
    ctx.report_extra()["output_pixel_type"] = out.type;
    auto stage = ctx.stage("write");
    io::write_volume_output(ctx, loaded.volume, opt.output, out);
}

}  // namespace

int main(int argc, char** argv) {
    using fovea::cli::ParamRole;
    Options opt;
    fovea::cli::ParamTable params;
    params.add("input", opt.input, "Volume file or - for stdin").as(ParamRole::input).must();
    params.add("output", opt.output, "Output volume (.nrrd .nhdr .mha .mhd) or - for stdout (NRRD)").as(ParamRole::output).must();
    opt.out.type = "input";  // a converter keeps the pixel type unless asked
    fovea::io::add_volume_output_params(params, opt.out, true);
    fovea::add_nan_param(params, opt.nan);
    params.add("component", opt.component,
               "A vector volume (e.g. gradient-shade --gradient-out): write this component, or the vectors' length, as "
               "a scalar volume [default: the vectors as they are]")
        .one_of({"0", "1", "2", "magnitude"});
    params.add("max-memory", opt.max_memory,
               "Refuse an input whose estimated peak memory (from its header) exceeds this [default: physical memory]")
        .named("SIZE");
    const fovea::ToolInfo info{"fovea-volume-convert", "Convert a volume between NRRD, NHDR, MetaImage (.mha/.mhd) and pipes",
                               "Geometry (spacing, origin, oblique directions), metadata and the pixel type (unless --type) are "
                               "kept; voxels pass through float32, so they are exact for 8- and 16-bit integers, float and "
                               "integers up to 2^24 in magnitude; an output type that cannot hold them rounds and clamps "
                               "with a warning. NaN/Inf are kept unless --nan says otherwise (integer outputs clamp them).",
                               false};
    return fovea::run_tool(argc, argv, info, params, [&](fovea::ToolContext& ctx) { run(ctx, opt); });
}
