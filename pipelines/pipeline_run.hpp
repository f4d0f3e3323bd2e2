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
    std::string manifest;  // where a single input's manifest goes instead of manifest_path() (exported jobs)
};

// Before any work: makes the output folders and runs every step's checks for
// every input (paths, formats, option combinations); UsageError at the first problem.
void prepare_outputs(const PipelineSpec& spec);

// Status, outputs, time, error and the steps' tool reports of one input.
nlohmann::json run_input(const PipelineSpec& spec, std::size_t index, const RunSettings& settings);

// Peak memory of one input's chain in bytes, from headers only, with what a run holds at any size
// (but not the libraries, which the caller measures, nor the threads: thread_memory_bytes).
double estimate_memory(const PipelineSpec& spec, const InputSource& input);
// What a run's threads hold beyond the model of its data (their own buffers and malloc arenas).
double thread_memory_bytes(int threads);

// Where a finished input records its spec hash and outputs (for resuming).
std::string manifest_path(const PipelineSpec& spec, const InputSource& input);

// How a batch fits its memory budget: each input's estimate (what this process holds, the chain's peak and
// its threads), why an input cannot run (empty if it can), its threads (its worker's, fewer when only fewer
// fit the budget), the workers and their threads.
struct MemoryPlan {
    std::vector<double> estimate;
    std::vector<std::string> error;
    std::vector<int> threads;
    int workers = 1;
    int threads_per_worker = 1;
};
MemoryPlan plan_memory(const PipelineSpec& spec, int jobs, int threads, double max_memory);

// The resolved plan --dry-run prints: every input, every step with its final parameters, every output, and the
// memory estimate a run uses (plan_memory's); an input a run would refuse gets its "error".
nlohmann::json resolved_plan(const PipelineSpec& spec, int jobs, int threads, double max_memory);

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

}  // namespace fovea::pipeline
