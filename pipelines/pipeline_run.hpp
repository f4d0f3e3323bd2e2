// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Running a spec: one input through its chain of steps in memory, and a batch
// of inputs over parallel worker processes within a memory budget.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipelines/pipeline_spec.hpp"

namespace fovea::pipeline {

struct RunSettings {
    int threads = 1;  // per input
    bool quiet = false;
    std::string plan = "auto";
    bool force = false;  // redo inputs whose outputs are up to date
};

// Before any work: makes the output folders and runs every step's checks for
// every input (paths, formats, option combinations); UsageError at the first problem.
void prepare_outputs(const PipelineSpec& spec);

// Status, outputs, time, error and the steps' tool reports of one input.
nlohmann::json run_input(const PipelineSpec& spec, std::size_t index, const RunSettings& settings);

// Peak memory of one input's chain in bytes, from headers only.
double estimate_memory(const PipelineSpec& spec, const InputSource& input);

// Where a finished input records its spec hash and outputs (for resuming).
std::string manifest_path(const PipelineSpec& spec, const InputSource& input);

// The resolved plan --dry-run prints: every input, every step with its final parameters, every output, and the
// memory estimate a run uses (what this process holds plus the chain's peak); an input over `max_memory` gets
// the "error" a run would refuse it with.
nlohmann::json resolved_plan(const PipelineSpec& spec, double max_memory);

struct BatchSettings {
    int jobs = 1;
    int threads = 1;  // in total; divided among workers
    double max_memory = 0.0;
    RunSettings run;
    // How a worker process reruns this spec for one input: the executable and
    // the --set overrides (the batch adds its spec snapshot, the input, --threads and --worker-report).
    std::string executable;
    std::vector<std::string> sets;
};

// Runs every input; returns the summary (each input's status, outputs, time and error).
nlohmann::json run_batch(const PipelineSpec& spec, const BatchSettings& settings);

// A Snakemake workflow with one job per input, each calling `fovea-pipeline run` for that input.
std::string snakemake_workflow(const PipelineSpec& spec, const std::string& executable, const std::vector<std::string>& spec_args);

}  // namespace fovea::pipeline
