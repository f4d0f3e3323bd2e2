// SPDX-License-Identifier: GPL-3.0-or-later
// libFuzzer target: NIfTI-1 files through fovea's reader (its own header checks, then ITK's NIfTI reader).
// The first byte picks the name: even .nii, odd .nii.gz (then the rest is read through zlib). Refusals
// (InputError) are the expected outcome for garbage; crashes, hangs, leaks and huge allocations are bugs.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "tools/common/errors.hpp"
#include "tools/volume_io/volume_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    static const std::filesystem::path dir = [] {
        auto d = std::filesystem::temp_directory_path() / ("fovea-fuzz-nifti-" + std::to_string(getpid()));
        std::filesystem::create_directories(d);
        return d;
    }();
    const std::filesystem::path file = dir / (data[0] % 2 ? "input.nii.gz" : "input.nii");
    {
        std::ofstream out(file, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(data + 1), std::streamsize(size - 1));
    }
    try {
        fovea::io::read_volume_info(file.string());
        fovea::io::read_volume(file.string());
    } catch (const fovea::InputError&) {
    } catch (const fovea::UsageError&) {
    }
    std::filesystem::remove(file);
    return 0;
}
