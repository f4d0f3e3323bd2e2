// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// File handling shared by the tools: atomic outputs (docs/methods.md 2), refusing
// an output that is an input, and spooling stdin/stdout ('-') through
// temporary files because ITK opens files by name, more than once.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace fovea::files {

namespace fs = std::filesystem;

inline bool is_stdio(const std::string& path) { return path == "-"; }

// A C stream closed when it goes out of scope (its close errors unseen: writers that care call fclose first).
struct FileCloser {
    void operator()(std::FILE* f) const {
        if (f) std::fclose(f);
    }
};
using UniqueFile = std::unique_ptr<std::FILE, FileCloser>;

// Throws InputError unless `path` names an existing regular file.
void check_input_file(const std::string& path);

// Checks an output before any work: its folder exists, it is not a folder,
// and it is none of the inputs (also through links). Throws InputError.
void check_output_path(const std::string& output, const std::vector<std::string>& inputs);

// An output being written: everything goes into a hidden temporary folder
// beside the target (so detached data files keep their final names), and
// commit() moves the files into place, the named file last. Destroying an
// uncommitted PendingOutput removes all of it: no half-written outputs.
// For '-', commit() copies the single file to stdout.
class PendingOutput {
public:
    // `spool_extension` names the temporary file for '-' (".nrrd").
    explicit PendingOutput(const std::string& final_path, const std::string& spool_extension = ".nrrd");
    ~PendingOutput();
    PendingOutput(const PendingOutput&) = delete;
    PendingOutput& operator=(const PendingOutput&) = delete;

    // Where the writer should write; companion files go beside it.
    const fs::path& write_path() const { return write_path_; }
    void commit();

private:
    std::string final_path_;
    fs::path temp_dir_;
    fs::path write_path_;
    bool committed_ = false;
};

// stdin copied into a temporary file with the given extension; removed on destruction.
class SpooledStdin {
public:
    explicit SpooledStdin(const std::string& extension);
    ~SpooledStdin();
    SpooledStdin(const SpooledStdin&) = delete;
    SpooledStdin& operator=(const SpooledStdin&) = delete;
    const fs::path& path() const { return path_; }

private:
    fs::path dir_;
    fs::path path_;
};

// Atomic text write. With make_folders, missing parent folders are created
// (for caches); otherwise a missing folder is an error.
void write_text_atomic(const fs::path& path, const std::string& text, bool make_folders = false);
std::string read_text_if_exists(const fs::path& path);

// FFTW wisdom cache: $FOVEA_WISDOM, else $XDG_CACHE_HOME/fovea/fftwf.wisdom,
// else ~/.cache/fovea/fftwf.wisdom.
fs::path wisdom_path();

// Lower-case extension including the dot; ".nii.gz"-style double extensions
// are not special here, but ".gz" after .nrrd is not used by fovea formats.
std::string extension_of(const std::string& path);

}  // namespace fovea::files
