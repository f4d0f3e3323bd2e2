// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/step_tool.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/memory_budget.hpp"
#include "tools/image_io/image_writer_plugin.hpp"
#include "tools/volume_io/volume_outputs.hpp"

namespace fovea {
namespace {

std::string path_with_role(const cli::ParamTable& params, cli::ParamRole role) {
    for (const auto& p : params.params())
        if (p.role == role && p.was_set) return p.value_json().get<std::string>();
    return {};
}

}  // namespace

void add_memory_budget_param(Step& step, std::string& max_memory) {
    step.params()
        .add("max-memory", max_memory, "Refuse an input whose estimated peak memory (from its header) exceeds this [default: physical memory]")
        .named("SIZE");
}

void refuse_over_budget(ToolContext& ctx, const Step& step, const std::string& input, const std::string& max_memory) {
    // From the header alone, before any data is read (stdin is only known once spooled).
    if (!step.generates_volume() && files::is_stdio(input)) return;
    const double budget = max_memory.empty() ? physical_memory_bytes() : parse_memory_size(max_memory, "--max-memory");
    const Geometry header = step.generates_volume() ? Geometry{} : io::read_volume_info(input).geometry;
    const double estimate = resident_memory_bytes() + step.estimate(header).bytes +
                            io::image_writer_bytes(step.planned_outputs(path_with_role(step.params(), cli::ParamRole::output)));
    ctx.report_extra()["memory_estimate_mib"] = mib_rounded_up(estimate);
    if (estimate > budget)
        throw InputError((input.empty() ? std::string() : input + ": ") + "estimated peak memory " + mib_text(estimate) +
                         " exceeds --max-memory " + mib_text(budget));
}

int run_step_tool(int argc, char** argv, Step& step) {
    std::string max_memory;
    add_memory_budget_param(step, max_memory);
    return run_tool(argc, argv, step.info(), step.params(), [&](ToolContext& ctx) {
        const std::string input = path_with_role(step.params(), cli::ParamRole::input);
        const std::string output = path_with_role(step.params(), cli::ParamRole::output);
        step.check(output, input.empty() ? std::vector<std::string>{} : std::vector<std::string>{input});
        refuse_over_budget(ctx, step, input, max_memory);
        Volume volume;
        if (!step.generates_volume()) volume = std::move(io::read_input(ctx, input).volume);
        step.run(ctx, std::move(volume), input, output);
    });
}

}  // namespace fovea
