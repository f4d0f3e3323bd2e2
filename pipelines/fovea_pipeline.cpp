// SPDX-License-Identifier: GPL-3.0-or-later
// fovea-pipeline: runs JSON pipeline specs (pipelines/README.md) that chain
// fovea's tools in memory, for one input or a batch over parallel workers;
// exports a batch as a Snakemake workflow; prints the spec schema.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <thread>

#include "fovea_version.hpp"
#include "pipelines/pipeline_run.hpp"
#include "pipelines/pipeline_spec.hpp"
#include "pipelines/snakemake_export.hpp"
#include "tools/common/counted.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/memory_budget.hpp"
#include "tools/common/parse_errors.hpp"

namespace {

using namespace fovea;
using namespace fovea::pipeline;
using nlohmann::json;
namespace fs = std::filesystem;

// What a summary or an exported workflow must not overwrite: the spec, every input, every planned output.
std::vector<std::string> protected_paths(const PipelineSpec& spec) {
    std::vector<std::string> keep{spec.file};
    for (const auto& input : spec.inputs) {
        if (!input.path.empty()) keep.push_back(input.path);
        for (const auto& b : bind_steps(spec, input))
            for (const auto& out : b.step->planned_outputs(b.save_path)) keep.push_back(out);
        keep.push_back(manifest_path(spec, input));
    }
    return keep;
}

void write_json(const std::string& path, const json& j) {
    if (path == "-") {
        std::cout << j.dump(2) << "\n";
        return;
    }
    files::write_text_atomic(path, j.dump(2) + "\n");
}

std::string self_executable(const char* argv0) {
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    return ec ? fs::absolute(argv0).string() : self.string();
}

// How an exported workflow's jobs call this program: by name when PATH finds this very file
// (an installation shared by the cluster's nodes), else by its absolute path.
std::string executable_for_jobs(const std::string& self) {
    const char* path = std::getenv("PATH");
    std::string dirs = path ? path : "";
    for (std::size_t start = 0; start <= dirs.size();) {
        const std::size_t end = std::min(dirs.find(':', start), dirs.size());
        const fs::path candidate = fs::path(dirs.substr(start, end - start)) / "fovea-pipeline";
        std::error_code ec;
        if (end > start && fs::exists(candidate, ec)) return fs::equivalent(candidate, self, ec) ? "fovea-pipeline" : self;
        start = end + 1;
    }
    return self;
}

// The shipped specs: share/fovea/pipelines beside the executable's bin/ folder, in an
// installation and in the build tree (which holds a copy).
fs::path shipped_spec_dir(const char* argv0) {
    return fs::path(self_executable(argv0)).parent_path().parent_path() / "share" / "fovea" / "pipelines";
}

// `run xray-preview`: an argument that is no file and no path names a shipped spec.
std::string resolve_spec(const std::string& arg, const char* argv0) {
    std::error_code ec;
    if (arg.empty() || fs::exists(arg, ec) || arg.find('/') != std::string::npos) return arg;
    const fs::path dir = shipped_spec_dir(argv0);
    fs::path named = dir / arg;
    if (named.extension() != ".json") named += ".json";
    if (fs::is_regular_file(named, ec)) return named.string();
    std::vector<std::string> shipped;
    for (const auto& entry : fs::directory_iterator(dir, ec))
        if (entry.path().extension() == ".json" && entry.path().stem() != "schema") shipped.push_back(entry.path().stem().string());
    std::sort(shipped.begin(), shipped.end());
    std::string list;
    for (const auto& s : shipped) list += (list.empty() ? "" : ", ") + s;
    throw UsageError(arg + ": no such spec file, and no shipped pipeline of that name (shipped: " +
                     (list.empty() ? "none found in " + dir.string() : list) + ")");
}

struct SpecArgs {
    std::string spec, shown, spec_dir;
    std::vector<std::string> sets, inputs;

    Overrides overrides() const { return {sets, inputs, shown, spec_dir}; }
};

void add_spec_args(CLI::App* cmd, SpecArgs& a) {
    cmd->add_option("spec", a.spec, "Pipeline spec (JSON), or the name of a shipped one (xray-preview, slice-interpolation, registration-resampling)")->required()->type_name("SPEC.json");
    // One value per occurrence, so `--input a.nrrd SPEC.json` does not take the spec as a second input.
    cmd->add_option("--set", a.sets, "Override a step parameter (command-line syntax), STEP.save=PATTERN, vars.NAME=VALUE or output_dir=DIR")
        ->type_name("STEP.PARAM=VALUE")
        ->allow_extra_args(false);
    cmd->add_option("--input", a.inputs, "Run on this input (a path or a glob pattern) instead of the spec's inputs (repeatable)")
        ->type_name("PATH")
        ->allow_extra_args(false);
    cmd->add_option("--spec-name", a.shown, "The spec's name in messages (how batch workers are started)")->group("");
    cmd->add_option("--spec-dir", a.spec_dir, "The original spec's folder, {spec_dir} (how batch workers are started)")->group("");
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"Run fovea pipeline specs: tools chained in memory, single inputs or batches", "fovea-pipeline"};
    app.footer("A spec names inputs, an ordered list of tool steps (a step's params are the tool's long options) and where "
               "their outputs go; see pipelines/README.md. Exit codes: 0 success, 1 an input failed, 2 a spec or usage error "
               "(nothing was run).");
    app.set_version_flag("--version", std::string("fovea-pipeline (fovea) ") + version + ", commit " + commit);
    app.require_subcommand(1);
    app.get_formatter()->column_width(34);

    SpecArgs spec_args;
    int jobs = 1;
    int threads = std::max(1u, std::thread::hardware_concurrency());
    std::string max_memory;
    bool dry_run = false, force = false, quiet = false;
    std::string report, worker_report, manifest, plan = "auto";
    int only = -1;
    CLI::App* run = app.add_subcommand("run", "Run a spec on its inputs (or --input)");
    add_spec_args(run, spec_args);
    run->add_option("--jobs", jobs, "Parallel worker processes for a batch [default: 1]")->check(CLI::Range(1, 256));
    run->add_option("--threads", threads, "Threads in total, divided among workers [default: all cores]")->check(CLI::Range(1, 1024));
    run->add_option("--max-memory", max_memory, "Memory budget: workers x estimated peak stays under it [default: physical memory]")
        ->type_name("SIZE");
    run->add_flag("--dry-run", dry_run, "Print the resolved plan (inputs, steps with final parameters, outputs) and run nothing");
    run->add_flag("--force", force, "Redo inputs whose outputs exist and were made by this spec");
    run->add_flag("--quiet", quiet, "No warnings or progress on stderr");
    run->add_option("--report", report, "Write the batch summary JSON (each input's status, outputs, time, error); - for stdout")
        ->type_name("FILE|-");
    run->add_option("--plan", plan, "FFTW planning for every step [default: auto]")->check(CLI::IsMember({"auto", "estimate", "measure"}));
    run->add_option("--manifest", manifest, "Write the input's manifest here instead of OUTPUT_DIR/.fovea-pipeline (one input only; how exported workflows name their jobs' outputs)")
        ->type_name("FILE");
    run->add_option("--only", only, "Run only the input with this index (how batch workers are started)")->group("");
    run->add_option("--worker-report", worker_report, "Where a worker writes its input's result")->group("");

    SpecArgs export_args;
    SnakemakeSettings export_settings;
    std::string export_memory;
    bool snakemake = false;
    CLI::App* exp = app.add_subcommand("export", "Turn a batch into a workflow folder for Snakemake (one job per input; see pipelines/README.md)");
    add_spec_args(exp, export_args);
    exp->add_flag("--snakemake", snakemake, "Write a Snakemake workflow (the only engine so far)")->required();
    exp->add_option("-o,--output", export_settings.folder, "The workflow's folder: workflow/Snakefile, config/ (spec, sample sheet), profiles/slurm/")
        ->required()
        ->type_name("DIR");
    exp->add_option("--threads-per-job", export_settings.threads_per_job, "Threads each job asks for and uses [default: 1]")->check(CLI::Range(1, 1024));
    exp->add_option("--plan", export_settings.plan, "The jobs' FFTW planning [default: auto]")->check(CLI::IsMember({"auto", "estimate", "measure"}));
    exp->add_option("--max-memory", export_memory, "Reject inputs whose estimated peak exceeds this (the largest node's memory) [default: no limit]")
        ->type_name("SIZE");

    std::string schema_output = "-";
    CLI::App* schema = app.add_subcommand("schema", "Print the JSON Schema of specs (generated from the tools' parameters)");
    schema->add_option("-o,--output", schema_output, "Write it here instead of stdout")->type_name("FILE");

    signal(SIGXFSZ, SIG_IGN);  // past ulimit -f, writes fail with an error instead of killing the run
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) return app.exit(e);
        std::cerr << "fovea-pipeline: " << fovea::cli::explain_parse_error(app, e) << " (see --help)\n";
        return 2;
    }

    try {
        spec_args.spec = resolve_spec(spec_args.spec, argv[0]);
        export_args.spec = resolve_spec(export_args.spec, argv[0]);
        if (schema->parsed()) {
            write_json(schema_output, spec_schema());
            return 0;
        }
        if (exp->parsed()) {
            const PipelineSpec spec = load_spec(export_args.spec, export_args.overrides());
            export_settings.executable = executable_for_jobs(self_executable(argv[0]));
            if (!export_memory.empty()) export_settings.max_memory = parse_memory_size(export_memory, "--max-memory");
            const SnakemakeExport done = export_snakemake(spec, export_settings);
            for (const auto& [input, reason] : done.rejected) std::cerr << "fovea-pipeline: rejected " << input << ": " << reason << "\n";
            const std::size_t total = done.exported + done.rejected.size();
            if (done.exported == 0) {
                std::cerr << "fovea-pipeline: every input was rejected; nothing written\n";
                return 1;
            }
            std::cerr << "fovea-pipeline: exported " << done.exported << " of " << counted(total, "input") << " to " << export_settings.folder
                      << (done.rejected.empty() ? std::string() : " (rejected ones listed in " + (fs::path(export_settings.folder) / "config" / "rejected.tsv").string() + ")")
                      << "; run: cd " << export_settings.folder << " && snakemake --cores N (or --profile profiles/slurm)\n";
            return done.rejected.empty() ? 0 : 1;
        }
        PipelineSpec spec = load_spec(spec_args.spec, spec_args.overrides());
        if (only >= 0) {
            if (std::size_t(only) >= spec.inputs.size())
                throw UsageError("--only: input " + std::to_string(only) + " of " + std::to_string(spec.inputs.size()));
            spec.inputs = {spec.inputs[std::size_t(only)]};
        }
        const double budget = max_memory.empty() ? physical_memory_bytes() : parse_memory_size(max_memory, "--max-memory");
        if (dry_run) {
            // Refuses what a run would refuse, with the same line and exit status.
            const json plan = resolved_plan(spec, jobs, threads, budget);
            write_json("-", plan);
            bool refused = false;
            for (const json& input : plan["inputs"])
                if (input.contains("error")) {
                    if (!quiet) std::cerr << "fovea-pipeline: failed " << input["input"].get<std::string>() << ": " << input["error"].get<std::string>() << "\n";
                    refused = true;
                }
            return refused ? 1 : 0;
        }
        if (!report.empty() && report != "-") files::check_output_path(report, protected_paths(spec));
        if (!manifest.empty()) {
            if (spec.inputs.size() != 1) throw UsageError("--manifest: for one input (this run has " + counted(spec.inputs.size(), "input") + ")");
            std::vector<std::string> keep = protected_paths(spec);
            keep.pop_back();  // the input's usual manifest: this one replaces it
            // Its folder is made when the manifest is written, the run's last act, so a refused or failed run
            // leaves nothing behind; here only what would stop that write is checked.
            const fs::path folder = fs::path(manifest).parent_path();
            std::error_code ec;
            if (folder.empty() || fs::exists(folder, ec)) {
                files::check_output_path(manifest, keep);
            } else {
                fs::path existing = folder;  // its nearest existing ancestor
                while (!existing.empty() && !fs::exists(existing, ec)) existing = existing.parent_path();
                if (existing.empty()) existing = ".";
                if (!fs::is_directory(existing, ec))
                    throw InputError(manifest, "its folder cannot be made: " + existing.string() + " is a file");
                if (access(existing.c_str(), W_OK) != 0)
                    throw InputError(manifest, "its folder cannot be made: " + existing.string() + " is not writable");
            }
        }
        prepare_outputs(spec);
        if (!worker_report.empty()) {
            // A worker: one input, its result where the batch reads it.
            RunSettings settings{threads, quiet, plan, force, manifest};
            const json r = run_input(spec, 0, settings);
            files::write_text_atomic(worker_report, r.dump() + "\n");
            return r["status"] == "failed" ? 1 : 0;
        }
        BatchSettings batch;
        batch.jobs = jobs;
        batch.threads = threads;
        batch.max_memory = budget;
        batch.run = {threads, quiet, plan, force, manifest};
        batch.executable = self_executable(argv[0]);
        batch.sets = spec_args.sets;
        const json summary = run_batch(spec, batch);
        if (!report.empty()) write_json(report, summary);
        return summary["failed"].get<std::size_t>() > 0 ? 1 : 0;
    } catch (const UsageError& e) {
        std::cerr << "fovea-pipeline: " << e.what() << "\n";
        return 2;
    } catch (const std::exception& e) {
        std::cerr << "fovea-pipeline: " << e.what() << "\n";
        return 1;
    }
}
