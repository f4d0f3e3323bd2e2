// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/common/files.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <random>

#include "tools/common/errors.hpp"

namespace fovea::files {
namespace {

// A run killed mid-write (SIGKILL, power loss) leaves its temporary folder;
// the next write of the same target removes those whose process is gone.
void remove_stale_temp_dirs(const fs::path& parent, const std::string& stem) {
    const std::string prefix = ".fovea-tmp-" + stem + "-";
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(parent, ec)) {
        const std::string name = entry.path().filename().string();
        if (name.rfind(prefix, 0) != 0 || !entry.is_directory(ec)) continue;
        const std::string rest = name.substr(prefix.size());  // PID-RANDOM
        const auto dash = rest.find('-');
        if (dash == std::string::npos || rest.find('-', dash + 1) != std::string::npos) continue;
        char* end = nullptr;
        const long pid = std::strtol(rest.c_str(), &end, 10);
        if (end != rest.c_str() + dash || pid <= 0) continue;
        if (kill(pid_t(pid), 0) != 0 && errno == ESRCH) fs::remove_all(entry.path(), ec);
    }
}

fs::path make_temp_dir(const fs::path& parent, const std::string& stem) {
    remove_stale_temp_dirs(parent, stem);
    std::random_device rd;
    for (int attempt = 0; attempt < 100; ++attempt) {
        const fs::path dir = parent / (".fovea-tmp-" + stem + "-" + std::to_string(getpid()) + "-" + std::to_string(rd() % 1000000));
        std::error_code ec;
        if (fs::create_directory(dir, ec)) return dir;
        if (ec && ec != std::errc::file_exists) throw InputError(parent.string(), "cannot create a temporary folder: " + ec.message());
    }
    throw InputError(parent.string(), "cannot create a temporary folder");
}

fs::path folder_of(const std::string& path) {
    const fs::path parent = fs::path(path).parent_path();
    return parent.empty() ? fs::path(".") : parent;
}

bool same_file(const fs::path& a, const fs::path& b) {
    std::error_code ec;
    if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
    return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

}  // namespace

void check_input_file(const std::string& path) {
    if (is_stdio(path)) return;
    std::error_code ec;
    const auto status = fs::status(path, ec);
    // Type none: stat failed otherwise than "not found" (a folder the user may not enter, a loop of links, an I/O
    // error). The file is not missing, so say what stat said.
    if (status.type() == fs::file_type::none) throw InputError(path, "cannot be reached: " + ec.message());
    if (!fs::exists(status)) throw InputError(path, "no such file");
    if (fs::is_directory(status)) throw InputError(path, "is a folder, not a file");
    if (!fs::is_regular_file(status)) throw InputError(path, "is not a regular file");
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
}

void check_output_path(const std::string& output, const std::vector<std::string>& inputs) {
    if (is_stdio(output)) return;
    if (output.empty()) throw UsageError("-o: an output path is required");
    std::error_code ec;
    const fs::path folder = folder_of(output);
    // Type none, as in check_input_file: the folder is not missing.
    if (const auto status = fs::status(folder, ec); !fs::is_directory(status))
        throw InputError(output, "output folder " + folder.string() +
                                     (status.type() == fs::file_type::none ? " cannot be reached: " + ec.message()
                                      : fs::exists(status)                 ? std::string(" is a file")
                                                                           : std::string(" does not exist")));
    if (fs::is_directory(output, ec)) throw InputError(output, "is a folder; give an output file name");
    if (access(folder.c_str(), W_OK) != 0) throw InputError(output, "output folder is not writable");
    for (const auto& input : inputs)
        if (!is_stdio(input) && same_file(output, input))
            throw InputError(output, "output is the same file as input " + input + "; refusing to overwrite an input");
}

PendingOutput::PendingOutput(const std::string& final_path, const std::string& spool_extension)
    : final_path_(final_path) {
    if (is_stdio(final_path)) {
        temp_dir_ = make_temp_dir(fs::temp_directory_path(), "stdout");
        write_path_ = temp_dir_ / ("stdout" + spool_extension);
    } else {
        const fs::path target(final_path);
        temp_dir_ = make_temp_dir(folder_of(final_path), target.filename().string());
        write_path_ = temp_dir_ / target.filename();
    }
}

PendingOutput::~PendingOutput() {
    std::error_code ec;
    fs::remove_all(temp_dir_, ec);
}

void PendingOutput::commit() {
    if (committed_) return;
    if (!fs::exists(write_path_)) throw InputError(final_path_, "the writer produced no file");
    if (is_stdio(final_path_)) {
        std::ifstream in(write_path_, std::ios::binary);
        std::cout << in.rdbuf();
        std::cout.flush();
        if (!std::cout) throw InputError("-", "writing to stdout failed");
    } else {
        // Companion files (detached data) first, so the header never points at nothing.
        std::vector<fs::path> written;
        for (const auto& entry : fs::directory_iterator(temp_dir_)) written.push_back(entry.path());
        std::stable_partition(written.begin(), written.end(), [&](const fs::path& p) { return p != write_path_; });
        const fs::path folder = folder_of(final_path_);
        for (const auto& file : written) {
            std::error_code ec;
            fs::rename(file, folder / file.filename(), ec);
            if (ec) throw InputError(final_path_, "cannot move the finished output into place: " + ec.message());
        }
    }
    committed_ = true;
}

SpooledStdin::SpooledStdin(const std::string& extension) {
    dir_ = make_temp_dir(fs::temp_directory_path(), "stdin");
    path_ = dir_ / ("stdin" + extension);
    std::ofstream out(path_, std::ios::binary);
    out << std::cin.rdbuf();
    out.close();
    if (!out) {
        std::error_code ec;
        fs::remove_all(dir_, ec);
        throw InputError("-", "cannot spool stdin into " + path_.string());
    }
}

SpooledStdin::~SpooledStdin() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
}

void write_text_atomic(const fs::path& path, const std::string& text, bool make_folders) {
    if (make_folders) {
        std::error_code ec;
        fs::create_directories(folder_of(path.string()), ec);
    }
    check_output_path(path.string(), {});
    PendingOutput pending(path.string());
    {
        std::ofstream out(pending.write_path(), std::ios::binary);
        out << text;
        out.close();
        if (!out) throw InputError(path.string(), "write failed");
    }
    pending.commit();
}

std::string read_text_if_exists(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return {};
    return std::string(std::istreambuf_iterator<char>(in), {});
}

fs::path wisdom_path() {
    if (const char* explicit_path = std::getenv("FOVEA_WISDOM"); explicit_path && *explicit_path) return explicit_path;
    if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) return fs::path(xdg) / "fovea" / "fftwf.wisdom";
    if (const char* home = std::getenv("HOME"); home && *home) return fs::path(home) / ".cache" / "fovea" / "fftwf.wisdom";
    return fs::temp_directory_path() / "fovea-fftwf.wisdom";
}

std::string extension_of(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

}  // namespace fovea::files
