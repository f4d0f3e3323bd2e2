// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// `fovea-pipeline export --snakemake`: a batch as a Snakemake workflow folder whose
// Snakefile does not depend on the number of inputs. One wildcard rule runs the
// whole chain of steps for one input (the steps share memory, so intermediates
// never touch the disk); the inputs, with each one's memory estimate, are a
// sample sheet; inputs that fail validation are reported here and not submitted.
#include <string>
#include <utility>
#include <vector>

#include "pipelines/pipeline_spec.hpp"

namespace fovea::pipeline {

struct SnakemakeSettings {
    std::string folder;          // the workflow folder (the working directory snakemake runs in)
    std::string executable;      // how jobs call fovea-pipeline: a name on PATH or an absolute path
    int threads_per_job = 1;
    std::string plan = "auto";   // the jobs' FFTW planning
    double max_memory = 0.0;     // inputs whose estimate exceeds it are rejected; 0 = no limit
};

struct SnakemakeExport {
    std::size_t exported = 0;
    std::vector<std::pair<std::string, std::string>> rejected;  // input, reason
};

// Writes FOLDER/workflow/Snakefile, FOLDER/config/{config.yaml,spec.json,samples.tsv[,rejected.tsv]}
// and FOLDER/profiles/slurm/config.yaml. Refuses (UsageError) a folder holding a workflow it did not
// write, and writes nothing when every input is rejected.
SnakemakeExport export_snakemake(const PipelineSpec& spec, const SnakemakeSettings& settings);

// The path as Snakemake sees it from the workflow folder `workdir` (canonical): absolute paths stay absolute,
// relative ones are rebased (the folder part resolved, so `link/..` is physical; the file itself not).
std::string path_from_workdir(const std::string& path, const std::string& workdir);

}  // namespace fovea::pipeline
