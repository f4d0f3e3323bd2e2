// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipelines/pipeline_run.hpp"
#include "tools/common/counted.hpp"
#include "tools/image_io/image_writer_plugin.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>

#include "fovea_version.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/memory_budget.hpp"
#include "tools/phantom_step.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fovea::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using clock_type = std::chrono::steady_clock;

double seconds_since(clock_type::time_point t) { return std::chrono::duration<double>(clock_type::now() - t).count(); }

// For each slot (0 = input, i + 1 = step i): the last step that reads it, or -1.
std::vector<int> last_readers(const PipelineSpec& spec) {
    std::vector<int> last(spec.steps.size() + 1, -1);
    for (std::size_t i = 0; i < spec.steps.size(); ++i) last[spec.steps[i].from_slot] = int(i);
    return last;
}

// "input(ct.nrrd) > iso(resample-iso) > frontal(fvr-project)": how step i's product was made.
std::string chain_of(const PipelineSpec& spec, const InputSource& input, std::size_t slot) {
    if (slot == 0) return "input(" + input.label + ")";
    const StepSpec& s = spec.steps[slot - 1];
    return chain_of(spec, input, s.from_slot) + " > " + s.name + "(" + s.tool + ")";
}

Geometry input_geometry(const InputSource& input) {
    if (!input.path.empty()) return io::read_volume_info(input.path).geometry;
    return static_cast<const PhantomStep&>(*bind_phantom(input, "inputs")).grid();
}

Volume load_input(const InputSource& input, const RunSettings& settings, json& reports) {
    if (!input.path.empty()) {
        auto start = clock_type::now();
        Volume v = std::move(io::read_volume(input.path, 0.0, settings.threads).volume);
        reports.push_back({{"step", "input"}, {"path", input.path}, {"seconds", seconds_since(start)}});
        return v;
    }
    auto phantom = bind_phantom(input, "inputs");
    ToolContext ctx(phantom->info(), settings.threads, settings.quiet, settings.plan);
    Volume v = phantom->run(ctx, Volume(), "", "");
    json report = ctx.report_json();
    report["step"] = "input";
    report["parameters"] = phantom->params().values_json();
    reports.push_back(report);
    return v;
}

// A damaged or unreadable manifest (or worker report) reads as null: "not done".
json read_manifest(const std::string& path) {
    try {
        const std::string text = files::read_text_if_exists(path);
        return text.empty() ? json() : json::parse(text);
    } catch (const std::exception&) {
        return json();
    }
}

// What the input was when its outputs were made: a file's absolute path, size
// and modification time, or a generated input's parameters.
std::string input_signature(const InputSource& input) {
    if (input.path.empty()) return "phantom " + input.phantom.dump();
    std::error_code ec;
    const auto size = fs::file_size(input.path, ec);
    const auto time = fs::last_write_time(input.path, ec).time_since_epoch().count();
    return fs::absolute(input.path).lexically_normal().string() + " " + std::to_string(size) + " " + std::to_string(time);
}

bool up_to_date(const PipelineSpec& spec, const InputSource& input, const std::string& manifest, json& outputs) {
    const json m = read_manifest(manifest);
    try {
        if (!m.is_object() || m.value("spec_hash", "") != spec.hash || m.value("input_signature", "") != input_signature(input) ||
            !m.contains("outputs") || !m["outputs"].is_array())
            return false;
        std::error_code ec;
        for (const auto& o : m["outputs"])
            if (!o.is_string() || !fs::exists(o.get<std::string>(), ec)) return false;
    } catch (const json::exception&) {
        return false;  // well-formed JSON of the wrong shape
    }
    outputs = m["outputs"];
    return true;
}


}  // namespace

std::string manifest_path(const PipelineSpec& spec, const InputSource& input) {
    // Named after the input's absolute path, so another spelling of it finds the same manifest.
    const std::string identity = input.path.empty() ? input.label : fs::absolute(input.path).lexically_normal().string();
    return (fs::path(spec.output_dir) / ".fovea-pipeline" / (input.stem + "-" + hash_text(identity).substr(0, 8) + ".json")).string();
}

// What runs hold beyond the model of their steps' data. Measured as peak RSS minus the estimate on the
// bundled volumes and a 16 x 16 x 6 phantom through the shipped specs, 1 to 16 threads: up to 3.6 MiB at
// any size (the readers' and writers' working state) and 4.6 MiB per thread (FFT and beam buffers left in
// each thread's own malloc arena). Allowed with margin, since a cluster kills a job that exceeds its request.
constexpr double run_fixed_bytes = 8.0 * 1024.0 * 1024.0;
constexpr double run_thread_bytes = 6.0 * 1024.0 * 1024.0;

double thread_memory_bytes(int threads) { return run_thread_bytes * std::max(1, threads); }

double estimate_memory(const PipelineSpec& spec, const InputSource& input) {
    const auto bound = bind_steps(spec, input);
    const auto last = last_readers(spec);
    std::vector<Geometry> product(spec.steps.size() + 1);
    product[0] = input_geometry(input);
    auto bytes_of = [&](std::size_t slot) { return 4.0 * double(product[slot].voxel_count()); };
    double peak = bytes_of(0);
    for (std::size_t i = 0; i < bound.size(); ++i) {
        const Step::Estimate e = bound[i].step->estimate(product[spec.steps[i].from_slot]);
        product[i + 1] = e.product;
        double others = 0.0;  // products still waiting for a later step
        for (std::size_t slot = 0; slot <= i; ++slot)
            if (slot != spec.steps[i].from_slot && last[slot] > int(i)) others += bytes_of(slot);
        peak = std::max(peak, e.bytes + others);
    }
    peak += run_fixed_bytes;
    // The image writer, once loaded for a step's image output, stays loaded for the rest of the chain.
    for (std::size_t i = 0; i < bound.size(); ++i)
        if (const double writer = io::image_writer_bytes(bound[i].step->planned_outputs(bound[i].save_path)); writer > 0.0)
            return peak + writer;
    return peak;
}

void prepare_outputs(const PipelineSpec& spec) {
    // Folders made here are removed again (when still empty) if a check fails: a refused spec leaves nothing.
    std::vector<fs::path> made;
    auto make = [&](const fs::path& folder) {
        std::vector<fs::path> missing;
        for (fs::path f = folder; !f.empty() && !fs::exists(f); f = f.parent_path()) missing.push_back(f);
        fs::create_directories(folder);
        made.insert(made.end(), missing.begin(), missing.end());
    };
    try {
        make(spec.output_dir);
        for (const auto& input : spec.inputs) {
            auto bound = bind_steps(spec, input);
            for (std::size_t i = 0; i < bound.size(); ++i) {
                const std::string at = "steps[" + std::to_string(i) + "] (" + spec.steps[i].name + ")";
                try {
                    for (const auto& out : bound[i].step->planned_outputs(bound[i].save_path))
                        if (const fs::path folder = fs::path(out).parent_path(); !folder.empty()) make(folder);
                    bound[i].step->check(bound[i].save_path, {input.path, spec.file});
                } catch (const std::exception& e) {
                    throw UsageError(at + ", input " + input.label + ": " + e.what());
                }
            }
        }
    } catch (...) {
        std::error_code ec;
        for (const auto& f : made) fs::remove(f, ec);  // deepest first; fails harmlessly when not empty
        throw;
    }
}

json run_input(const PipelineSpec& spec, std::size_t index, const RunSettings& settings) {
    const InputSource& input = spec.inputs.at(index);
    const auto start = clock_type::now();
    json result{{"input", input.label}, {"stem", input.stem}, {"status", "ok"}, {"outputs", json::array()}, {"steps", json::array()}};
    const std::string manifest = settings.manifest.empty() ? manifest_path(spec, input) : settings.manifest;
    if (!settings.force) {
        json outputs;
        if (up_to_date(spec, input, manifest, outputs)) {
            result["status"] = "skipped";
            result["outputs"] = outputs;
            result["seconds"] = seconds_since(start);
            result["note"] = "outputs exist and were made by this spec (hash " + spec.hash + "); --force redoes";
            return result;
        }
    }
    std::string where = "input";
    try {
        auto bound = bind_steps(spec, input);
        for (std::size_t i = 0; i < bound.size(); ++i) {
            where = "steps[" + std::to_string(i) + "] (" + spec.steps[i].name + ")";
            if (bound[i].save_path.empty()) continue;
            const fs::path folder = fs::path(bound[i].save_path).parent_path();
            if (!folder.empty()) fs::create_directories(folder);
            bound[i].step->check(bound[i].save_path, {input.path, spec.file});
        }
        where = "input";
        const auto last = last_readers(spec);
        std::vector<std::optional<Volume>> slots(spec.steps.size() + 1);
        slots[0] = load_input(input, settings, result["steps"]);
        // Steps of this input share one memo (an FVR step's spectrum for the next FVR step of the
        // same volume). It is dropped unless the very next step can read it, so no other step runs
        // (and needs memory) while it is held.
        const auto memo = std::make_shared<StepMemo>();
        for (std::size_t i = 0; i < bound.size(); ++i) {
            const StepSpec& s = spec.steps[i];
            where = "steps[" + std::to_string(i) + "] (" + s.name + ")";
            // The last reader of a product takes it; earlier readers get a copy.
            Volume in = last[s.from_slot] == int(i) ? std::move(*slots[s.from_slot]) : *slots[s.from_slot];
            if (last[s.from_slot] == int(i)) slots[s.from_slot].reset();
            ToolContext ctx(bound[i].step->info(), settings.threads, settings.quiet, settings.plan);
            ctx.share_memo(memo);
            ctx.provenance() = {{"fovea_version", version},
                                {"fovea_pipeline", spec.name},
                                {"fovea_pipeline_spec_hash", spec.hash},
                                {"fovea_pipeline_steps", chain_of(spec, input, i + 1)}};
            const std::string input_name = s.from_slot == 0 ? input.label : input.label + " > " + spec.steps[s.from_slot - 1].name;
            Volume out = bound[i].step->run(ctx, std::move(in), input_name, bound[i].save_path);
            if (i + 1 == bound.size() || !bound[i + 1].step->reads_memo()) memo->clear();
            if (last[i + 1] >= 0) slots[i + 1] = std::move(out);
            json report = ctx.report_json();
            report["step"] = s.name;
            report["parameters"] = bound[i].step->params().values_json();
            for (const auto& o : report["outputs"]) result["outputs"].push_back(o["path"]);
            result["steps"].push_back(report);
        }
        files::write_text_atomic(manifest,
                                 json{{"spec_hash", spec.hash},
                                      {"pipeline", spec.name},
                                      {"input", input.label},
                                      {"input_signature", input_signature(input)},
                                      {"outputs", result["outputs"]}}
                                         .dump(2, ' ', false, json::error_handler_t::replace) +
                                     "\n",
                                 true);
    } catch (const std::bad_alloc&) {
        result["status"] = "failed";
        result["error"] = where + ": out of memory";
    } catch (const std::exception& e) {
        result["status"] = "failed";
        result["error"] = where + ": " + e.what();
    }
    result["seconds"] = seconds_since(start);
    return result;
}

namespace {
std::string over_budget(double estimate, double budget) {
    return "estimated peak memory " + mib_text(estimate) + " exceeds --max-memory " + mib_text(budget);
}
}  // namespace

MemoryPlan plan_memory(const PipelineSpec& spec, int jobs, int threads, double max_memory) {
    const std::size_t n = spec.inputs.size();
    MemoryPlan plan;
    plan.estimate.assign(n, 0.0);
    plan.error.assign(n, "");
    plan.threads.assign(n, 1);
    // Each worker also holds what this process holds before any data: the libraries.
    const double baseline = resident_memory_bytes();
    double largest = 0.0;  // of the inputs that fit at all (on one thread)
    for (std::size_t i = 0; i < n; ++i) {
        try {
            plan.estimate[i] = baseline + estimate_memory(spec, spec.inputs[i]);
        } catch (const std::exception& e) {
            plan.error[i] = std::string("input: ") + e.what();
            continue;
        }
        if (plan.estimate[i] + thread_memory_bytes(1) > max_memory) {
            plan.estimate[i] += thread_memory_bytes(1);  // what the refusal says
            plan.error[i] = over_budget(plan.estimate[i], max_memory);
        } else {
            largest = std::max(largest, plan.estimate[i]);
        }
    }
    // Threads in total are divided among the workers: no more workers than threads. Workers x memory
    // stays under the budget even when every worker holds the largest input.
    int workers = std::max(1, std::min({jobs, int(n), threads}));
    while (workers > 1 && double(workers) * (largest + thread_memory_bytes(threads / workers)) > max_memory) --workers;
    plan.workers = workers;
    plan.threads_per_worker = std::max(1, threads / workers);
    for (std::size_t i = 0; i < n; ++i) {
        if (!plan.error[i].empty()) continue;
        // An input that fits on one thread but not on all of its worker's runs on as many as fit.
        int t = plan.threads_per_worker;
        while (t > 1 && plan.estimate[i] + thread_memory_bytes(t) > max_memory) --t;
        plan.threads[i] = t;
        plan.estimate[i] += thread_memory_bytes(t);
    }
    return plan;
}

json resolved_plan(const PipelineSpec& spec, int jobs, int threads, double max_memory) {
    json plan{{"pipeline", spec.name}, {"spec", spec.file}, {"spec_hash", spec.hash}, {"output_dir", spec.output_dir},
              {"max_memory_mib", std::round(max_memory / (1024.0 * 1024.0))}, {"inputs", json::array()}};
    const MemoryPlan memory = plan_memory(spec, jobs, threads, max_memory);
    plan["workers"] = memory.workers;
    plan["threads_per_worker"] = memory.threads_per_worker;
    for (std::size_t k = 0; k < spec.inputs.size(); ++k) {
        const InputSource& input = spec.inputs[k];
        json entry{{"input", input.label}, {"stem", input.stem}, {"steps", json::array()}, {"outputs", json::array()}};
        if (!input.path.empty()) entry["path"] = input.path;
        else entry["phantom"] = bind_phantom(input, "inputs")->params().values_json();
        if (memory.estimate[k] > 0.0) entry["memory_estimate_mib"] = mib_rounded_up(memory.estimate[k]);
        if (!memory.error[k].empty()) entry["error"] = memory.error[k];
        else entry["threads"] = memory.threads[k];
        const auto bound = bind_steps(spec, input);
        for (std::size_t i = 0; i < bound.size(); ++i) {
            const StepSpec& s = spec.steps[i];
            entry["steps"].push_back({{"name", s.name}, {"tool", s.tool}, {"from", s.from}, {"params", bound[i].step->params().values_json()},
                                      {"save", bound[i].save_path.empty() ? json() : json(bound[i].save_path)}});
            for (const auto& out : bound[i].step->planned_outputs(bound[i].save_path)) entry["outputs"].push_back(out);
        }
        entry["manifest"] = manifest_path(spec, input);
        plan["inputs"].push_back(entry);
    }
    return plan;
}

namespace {

struct Worker {
    pid_t pid = -1;
    std::size_t index = 0;
    double memory = 0.0;
    std::string report;
    clock_type::time_point start;
};

// The worker's pid, or -1 with `fork_error` the errno of a refused fork (a process or memory limit).
pid_t spawn_worker(const BatchSettings& settings, const PipelineSpec& spec, const std::string& snapshot, std::size_t index, int threads,
                   const std::string& report, int& fork_error) {
    // The worker runs the spec exactly as this batch read it (a snapshot, not the file again) on
    // exactly this input (not the globs again): what it computes cannot drift from the batch's plan.
    std::vector<std::string> args{settings.executable, "run", snapshot, "--spec-name", spec.file, "--spec-dir", spec.spec_dir};
    for (const auto& s : settings.sets) args.insert(args.end(), {"--set", s});
    const InputSource& input = spec.inputs[index];
    if (input.path.empty()) args.insert(args.end(), {"--only", std::to_string(index)});
    else args.insert(args.end(), {"--input", input.path});
    for (const std::string& a : {std::string("--threads"), std::to_string(threads), std::string("--worker-report"), report})
        args.push_back(a);
    if (settings.run.force) args.push_back("--force");
    if (settings.run.quiet) args.push_back("--quiet");
    args.push_back("--plan");
    args.push_back(settings.run.plan);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t parent = getpid();
    const pid_t pid = fork();
    fork_error = pid < 0 ? errno : 0;  // before the destructors of args and argv may change errno
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGTERM);  // a killed batch takes its workers with it
        if (getppid() != parent) _exit(1);
        execv(settings.executable.c_str(), argv.data());
        _exit(127);
    }
    return pid;
}

volatile sig_atomic_t interrupted = 0;
void note_interrupt(int) { interrupted = 1; }

void announce(const json& r, bool quiet) {
    if (quiet && r["status"] != "failed") return;
    std::cerr << "fovea-pipeline: " << r["status"].get<std::string>() << " " << r["input"].get<std::string>();
    if (r.contains("error")) std::cerr << ": " << r["error"].get<std::string>();
    else
        std::cerr << " (" << counted(r["outputs"].size(), "output") << ", " << std::round(r.value("seconds", 0.0) * 10.0) / 10.0 << " s)";
    std::cerr << "\n";
}

}  // namespace

json run_batch(const PipelineSpec& spec, const BatchSettings& settings) {
    const auto start = clock_type::now();
    const std::size_t n = spec.inputs.size();
    std::string summary_note;
    std::vector<json> results(n);
    std::vector<bool> runnable(n, true);
    const MemoryPlan memory = plan_memory(spec, settings.jobs, settings.threads, settings.max_memory);
    const std::vector<double>& estimate = memory.estimate;
    for (std::size_t i = 0; i < n; ++i)
        if (!memory.error[i].empty()) {
            results[i] = {{"input", spec.inputs[i].label}, {"status", "failed"}, {"outputs", json::array()}, {"error", memory.error[i]}};
            runnable[i] = false;
        }
    const int workers = memory.workers;
    const int threads = memory.threads_per_worker;

    if (workers == 1) {
        RunSettings run = settings.run;
        run.threads = settings.threads;
        for (std::size_t i = 0; i < n; ++i) {
            if (!runnable[i]) {
                announce(results[i], settings.run.quiet);
                continue;
            }
            run.threads = memory.threads[i];
            results[i] = run_input(spec, i, run);
            results[i]["memory_estimate_mib"] = mib_rounded_up(estimate[i]);
            announce(results[i], settings.run.quiet);
        }
    } else {
        // Scratch folders of batches that were killed (their process is gone) are removed first.
        std::error_code ec;
        for (const auto& entry : fs::directory_iterator(fs::temp_directory_path(), ec)) {
            const std::string name = entry.path().filename().string();
            if (name.rfind("fovea-pipeline-", 0) != 0) continue;
            const std::string digits = name.substr(15);
            if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
            if (kill(pid_t(std::stol(digits)), 0) != 0 && errno == ESRCH) fs::remove_all(entry.path(), ec);
        }
        const fs::path scratch = fs::temp_directory_path() / ("fovea-pipeline-" + std::to_string(getpid()));
        fs::create_directories(scratch);
        const std::string snapshot = (scratch / "spec.json").string();
        files::write_text_atomic(snapshot, spec.source_text);
        // Ctrl-C or a kill stops the batch: workers are told to stop, nothing new starts,
        // and the summary says which inputs did not run.
        struct sigaction stop {};
        stop.sa_handler = note_interrupt;  // no SA_RESTART: waitpid returns on the signal
        struct sigaction old_int {}, old_term {};
        sigaction(SIGINT, &stop, &old_int);
        sigaction(SIGTERM, &stop, &old_term);
        std::vector<Worker> running;
        double in_use = 0.0;
        std::size_t next = 0;
        auto finish = [&](Worker& w, int status) {
            json r = read_manifest(w.report);  // the worker's report has the same shape as run_input's result
            if (!r.is_object()) {
                r = {{"input", spec.inputs[w.index].label}, {"status", "failed"}, {"outputs", json::array()}};
                r["error"] = WIFSIGNALED(status) ? "worker killed by signal " + std::to_string(WTERMSIG(status))
                                                 : "worker exited with status " + std::to_string(WEXITSTATUS(status)) + " without a report";
                r["seconds"] = seconds_since(w.start);
            }
            r["memory_estimate_mib"] = mib_rounded_up(w.memory);
            announce(r, settings.run.quiet);
            results[w.index] = r;
            in_use -= w.memory;
            fs::remove(w.report);
        };
        while (next < n || !running.empty()) {
            if (interrupted) {
                for (const Worker& w : running) kill(w.pid, SIGTERM);
                for (; next < n; ++next)
                    if (runnable[next])
                        results[next] = {{"input", spec.inputs[next].label}, {"status", "failed"}, {"outputs", json::array()},
                                         {"error", "not run: the batch was interrupted"}};
                if (running.empty()) break;
            }
            while (next < n && !runnable[next]) announce(results[next++], settings.run.quiet);
            const bool fits = next < n && (running.empty() || in_use + estimate[next] <= settings.max_memory);
            if (next < n && int(running.size()) < workers && fits) {
                Worker w;
                w.index = next;
                w.memory = estimate[w.index];
                w.report = (scratch / ("input-" + std::to_string(w.index) + ".json")).string();
                w.start = clock_type::now();
                int fork_error = 0;
                w.pid = spawn_worker(settings, spec, snapshot, w.index, memory.threads[w.index], w.report, fork_error);
                if (w.pid >= 0) {
                    ++next;
                    in_use += w.memory;
                    running.push_back(w);
                    continue;
                }
                // The system refused another process: try again when a running worker has ended. With none
                // running, fail this input alone; the next one tries again (under a lasting limit, at once).
                if (running.empty()) {
                    results[next] = {{"input", spec.inputs[next].label}, {"status", "failed"}, {"outputs", json::array()},
                                     {"error", std::string("cannot start a worker process: ") + std::strerror(fork_error)},
                                     {"memory_estimate_mib", mib_rounded_up(w.memory)}};
                    announce(results[next++], settings.run.quiet);
                    continue;
                }
            }
            if (running.empty()) continue;
            int status = 0;
            const pid_t done = waitpid(-1, &status, 0);
            if (done < 0) {
                if (errno == EINTR) continue;
                break;
            }
            auto it = std::find_if(running.begin(), running.end(), [&](const Worker& w) { return w.pid == done; });
            if (it == running.end()) continue;
            finish(*it, status);
            running.erase(it);
        }
        fs::remove_all(scratch, ec);
        sigaction(SIGINT, &old_int, nullptr);
        sigaction(SIGTERM, &old_term, nullptr);
    }
    if (interrupted) summary_note = "interrupted";

    json summary{{"pipeline", spec.name},
                 {"spec", spec.file},
                 {"spec_hash", spec.hash},
                 {"fovea_version", version},
                 {"workers", workers},
                 {"threads_per_worker", threads},  // settings.threads when one worker
                 {"max_memory_mib", std::round(settings.max_memory / (1024.0 * 1024.0))},
                 {"inputs", results}};
    std::size_t failed = 0;
    for (const auto& r : results) failed += r["status"] == "failed";
    summary["failed"] = failed;
    if (!summary_note.empty()) summary["note"] = summary_note;
    summary["seconds"] = seconds_since(start);
    return summary;
}

}  // namespace fovea::pipeline
