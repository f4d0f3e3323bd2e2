// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/common/tool.hpp"

#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>

#include "fovea_version.hpp"
#include "libresample/fft_plan_cache.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/parse_errors.hpp"

namespace fovea {
namespace {

using nlohmann::json;

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// VmHWM is this process's own high-water mark; getrusage's ru_maxrss is
// inherited across exec, so a tool started from a big process reported its parent's.
double peak_rss_mib() {
    std::ifstream status("/proc/self/status");
    for (std::string line; std::getline(status, line);)
        if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    return double(usage.ru_maxrss) / 1024.0;
}

int default_threads() {
    const unsigned n = std::thread::hardware_concurrency();
    return n == 0 ? 1 : int(n);
}

void bind_param(CLI::App& app, cli::Param& p) {
    std::string help = p.help;
    if (!p.default_text.empty()) help += " [default: " + p.default_text + "]";
    if (p.is_flag) {
        app.add_flag_callback("--" + p.name, [&p] { p.set_from_text(p, "true"); }, help);
        return;
    }
    std::string flag_names;
    switch (p.role) {
        case cli::ParamRole::positional:
        case cli::ParamRole::input: flag_names = p.name; break;
        case cli::ParamRole::output: flag_names = "-o,--" + p.name; break;
        case cli::ParamRole::option: flag_names = "--" + p.name; break;
    }
    auto* option = app.add_option_function<std::string>(
        flag_names, [&p](const std::string& text) { p.set_from_text(p, text); }, help);
    option->type_name(p.value_name);
    if (!p.implicit_value.empty()) option->expected(0, 1);
    if (p.required) option->required();
}

std::string output_path_of(const cli::ParamTable& params) {
    for (const auto& p : params.params())
        if (p.role == cli::ParamRole::output && p.was_set) return p.value_json().get<std::string>();
    return {};
}

void write_report(const std::string& path, const json& report) {
    const std::string text = report.dump(2) + "\n";
    if (path == "-") {
        std::cout << text << std::flush;
        return;
    }
    files::write_text_atomic(path, text);
}

}  // namespace

json geometry_json(const Geometry& g) {
    json direction = json::array();
    for (const auto& row : g.direction) direction.push_back(row);
    return {{"size", g.size}, {"spacing", g.spacing}, {"origin", g.origin}, {"direction", direction}};
}

ToolContext::ToolContext(const ToolInfo& info, int threads, bool quiet, std::string plan_rigor)
    : info_(info), threads_(threads), quiet_(quiet), plan_rigor_(std::move(plan_rigor)) {}

ToolContext::~ToolContext() {
    if (plans_.empty()) return;
    // Wisdom is an optimisation: failing to store it must not fail the run.
    try {
        const std::string wisdom = fft::export_wisdom();
        if (wisdom != wisdom_loaded_) files::write_text_atomic(files::wisdom_path(), wisdom, true);
    } catch (const std::exception& e) {
        if (!quiet_) std::cerr << info_.name << ": warning: FFTW wisdom not saved: " << e.what() << "\n";
    }
}

void ToolContext::warn(const std::string& message) {
    warnings_.push_back(message);
    if (!quiet_) std::cerr << info_.name << ": warning: " << message << "\n";
}

ToolContext::Stage::Stage(ToolContext& ctx, std::string name)
    : ctx_(ctx), name_(std::move(name)), start_(std::chrono::steady_clock::now()) {}

ToolContext::Stage::~Stage() {
    ctx_.stages_.push_back({{"stage", name_}, {"seconds", seconds_since(start_)}});
}

std::function<void(double)> ToolContext::progress(const std::string& label) {
    if (quiet_ || !isatty(STDERR_FILENO)) return {};
    auto start = std::chrono::steady_clock::now();
    auto drawn = std::make_shared<bool>(false);
    return [label, start, drawn](double fraction) {
        if (seconds_since(start) < 2.0 && !*drawn) return;
        *drawn = true;
        std::fprintf(stderr, "\r%s %3d%%%s", label.c_str(), int(fraction * 100.0 + 0.5), fraction >= 1.0 ? "\n" : "");
        std::fflush(stderr);
    };
}

void ToolContext::set_exit_status(int code, std::string report_status) {
    if (code < 3 || code > 125) throw std::logic_error("set_exit_status: " + std::to_string(code) + " is not a tool's own status (3..125)");
    exit_status_ = code;
    exit_status_name_ = std::move(report_status);
}

void ToolContext::record_input(const std::string& path, const Geometry& g, const std::string& geometry_source) {
    inputs_.push_back({{"path", path}, {"geometry", geometry_json(g)}});
    if (!geometry_source.empty()) inputs_.back()["geometry_source"] = geometry_source;
}

void ToolContext::record_output(const std::string& path, const Geometry& g) {
    outputs_.push_back({{"path", path}, {"geometry", geometry_json(g)}});
}

fft::PlanCache& ToolContext::plans(int fftw_threads) {
    if (!wisdom_read_) {
        wisdom_read_ = true;
        wisdom_loaded_ = files::read_text_if_exists(files::wisdom_path());
        if (!wisdom_loaded_.empty() && !fft::import_wisdom(wisdom_loaded_))
            warn("FFTW wisdom in " + files::wisdom_path().string() + " is unreadable; planning without it");
    }
    auto& cache = plans_[fftw_threads];
    if (!cache) cache = std::make_unique<fft::PlanCache>(fftw_threads, fft::parse_rigor(plan_rigor_));
    return *cache;
}

json ToolContext::report_json() const {
    json r{{"tool", info_.name},
           {"fovea_version", version},
           {"fovea_commit", commit},
           {"threads", threads_},
           {"inputs", inputs_},
           {"outputs", outputs_},
           {"stages", stages_},
           {"seconds", seconds_since(start_)},
           {"peak_rss_mib", peak_rss_mib()},
           {"warnings", warnings_}};
    if (info_.uses_fft) r["plan"] = plan_rigor_;
    if (!extra_.empty()) r["results"] = extra_;
    return r;
}

namespace {
std::string dicom_series_option;
}  // namespace

const std::string& dicom_series_choice() { return dicom_series_option; }

int run_tool(int argc, char** argv, const ToolInfo& info, cli::ParamTable& params,
             const std::function<void(ToolContext&)>& run) {
    int threads = default_threads();
    bool quiet = false;
    std::string report_path;
    std::string plan_rigor = "auto";

    CLI::App app{info.summary, info.name};
    if (!info.description.empty()) app.footer(info.description);
    app.set_version_flag("--version", std::string(info.name) + " (fovea) " + version + ", commit " + commit);
    app.get_formatter()->column_width(34);
    for (auto& p : params.params()) bind_param(app, p);
    app.add_option("--threads", threads, "Worker threads [default: all cores]")->check(CLI::Range(1, 1024));
    app.add_flag("--quiet", quiet, "No warnings or progress on stderr");
    app.add_option("--report", report_path, "Write a JSON report (parameters, geometry, timings, peak memory, warnings); - for stdout")
        ->type_name("FILE|-");
    app.add_option("--series", dicom_series_option, "A DICOM folder input holding several series: the SeriesInstanceUID to read")
        ->type_name("UID");
    if (info.uses_fft)
        app.add_option("--plan", plan_rigor, "FFTW planning: auto = measure where stored wisdom makes it cheap [default: auto]")
            ->check(CLI::IsMember({"auto", "estimate", "measure"}));

    try {
        app.parse(argc, argv);
        params.check_required();
        if (report_path == "-" && output_path_of(params) == "-")
            throw UsageError("--report: cannot share stdout with the output '-'");
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::cerr << info.name << ": " << cli::explain_parse_error(app, e) << " (see --help)\n";
        return 2;
    } catch (const UsageError& e) {
        std::cerr << info.name << ": " << e.what() << " (see --help)\n";
        return 2;
    }

    // Past a file-size limit (ulimit -f) a write must fail with an error we
    // report and clean up after, not kill the process mid-write.
    signal(SIGXFSZ, SIG_IGN);
    int status = 0;
    std::string error;
    ToolContext ctx(info, threads, quiet, plan_rigor);
    try {
        run(ctx);
    } catch (const UsageError& e) {
        status = 2;
        error = e.what();
    } catch (const std::bad_alloc&) {
        status = 1;
        error = "out of memory";
    } catch (const std::exception& e) {
        status = 1;
        error = e.what();
    }
    const bool failed = status != 0;
    if (failed) std::cerr << info.name << ": " << error << "\n";
    else status = ctx.exit_status();
    if (!report_path.empty()) {
        json report = ctx.report_json();
        report["parameters"] = params.values_json();
        report["status"] = failed ? "failed" : ctx.exit_status_name();
        if (failed) report["error"] = error;
        try {
            write_report(report_path, report);
        } catch (const std::exception& e) {
            std::cerr << info.name << ": " << e.what() << "\n";
            if (!failed) status = 1;
        }
    }
    return status;
}

}  // namespace fovea
