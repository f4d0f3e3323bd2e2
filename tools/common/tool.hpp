// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// The shared main of every fovea tool (docs/methods.md 3): parses the tool's
// ParamTable plus the common options, runs the tool, maps failures to exit
// codes (1 bad input / failed run, 2 usage), prints one-line errors and
// writes the --report JSON. A run that succeeds may end with a status of the
// tool's own (3 and up: fovea-volume-compare's "different").
#include <any>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libresample/volume.hpp"
#include "tools/common/params.hpp"

namespace fovea::fft {
class PlanCache;
}

namespace fovea {

// A product one pipeline step computes that a later step of the same input can
// reuse (the FVR spectrum of a volume). One entry: storing a new product drops
// the old one, so at most one stays alive between steps.
struct StepMemo {
    std::string key;  // what the product was computed from; empty = nothing held
    std::any value;
    void clear() {
        key.clear();
        value.reset();
    }
};

struct ToolInfo {
    std::string name;         // executable name
    std::string summary;      // one line for --help
    std::string description;  // a paragraph for --help (may be empty)
    bool uses_fft = false;    // adds --plan and the FFTW wisdom cache
};

// --series UID, every tool's: which DICOM series of a folder input to read (tools/volume_io/dicom_series.hpp);
// empty = the folder's only series.
const std::string& dicom_series_choice();

class ToolContext {
public:
    ToolContext(const ToolInfo& info, int threads, bool quiet, std::string plan_rigor);
    ~ToolContext();
    ToolContext(const ToolContext&) = delete;
    ToolContext& operator=(const ToolContext&) = delete;

    int threads() const { return threads_; }
    bool quiet() const { return quiet_; }

    // One line on stderr (unless --quiet) and an entry in the report.
    void warn(const std::string& message);
    const std::vector<std::string>& warnings() const { return warnings_; }

    // Times a named stage into the report; the stage ends when the returned
    // object goes out of scope.
    class Stage {
    public:
        Stage(ToolContext& ctx, std::string name);
        ~Stage();
        Stage(const Stage&) = delete;
        Stage& operator=(const Stage&) = delete;

    private:
        ToolContext& ctx_;
        std::string name_;
        std::chrono::steady_clock::time_point start_;
    };
    Stage stage(std::string name) { return Stage(*this, std::move(name)); }

    // A progress callback (fraction in [0,1]) that draws on stderr only when
    // it is a terminal, --quiet is off and the work has run for over 2 s.
    std::function<void(double)> progress(const std::string& label);

    // geometry_source: where a NIfTI input's grid came from (sform, qform, pixdim); empty for other formats.
    void record_input(const std::string& path, const Geometry& g, const std::string& geometry_source = {});
    void record_output(const std::string& path, const Geometry& g);
    // Key/values every volume output of this run carries (the pipeline runner's
    // spec hash and step chain).
    Metadata& provenance() { return provenance_; }
    const Metadata& provenance() const { return provenance_; }
    // Tool-specific report entries (measured values, chosen defaults).
    nlohmann::json& report_extra() { return extra_; }

    // A successful run's outcome other than 0 / "ok": the process exit code
    // (3..125; 1 and 2 stay failures and usage errors) and the report's
    // "status" for it. Failures (exceptions) still exit 1 or 2.
    void set_exit_status(int code, std::string report_status);
    int exit_status() const { return exit_status_; }
    const std::string& exit_status_name() const { return exit_status_name_; }

    // An FFT plan cache with `fftw_threads` threads per transform (1 when the
    // tool parallelises over beams or views itself), made on first use with
    // --plan; FFTW wisdom is read from and written back to the cache file.
    fft::PlanCache& plans(int fftw_threads = 1);

    // The memo this run shares with the other steps of its pipeline input, or
    // null for a standalone tool run (nothing after it could read one).
    StepMemo* shared_memo() { return memo_.get(); }
    void share_memo(std::shared_ptr<StepMemo> memo) { memo_ = std::move(memo); }

    nlohmann::json report_json() const;

private:
    friend class Stage;
    const ToolInfo& info_;
    int threads_;
    bool quiet_;
    std::string plan_rigor_;
    std::vector<std::string> warnings_;
    nlohmann::json stages_ = nlohmann::json::array();
    nlohmann::json inputs_ = nlohmann::json::array();
    nlohmann::json outputs_ = nlohmann::json::array();
    nlohmann::json extra_ = nlohmann::json::object();
    std::map<int, std::unique_ptr<fft::PlanCache>> plans_;
    std::shared_ptr<StepMemo> memo_;
    Metadata provenance_;
    int exit_status_ = 0;
    std::string exit_status_name_ = "ok";
    bool wisdom_read_ = false;
    std::string wisdom_loaded_;
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

nlohmann::json geometry_json(const Geometry& g);

// Runs a tool; returns the process exit code. `run` reads, computes, writes.
int run_tool(int argc, char** argv, const ToolInfo& info, cli::ParamTable& params,
             const std::function<void(ToolContext&)>& run);

}  // namespace fovea
