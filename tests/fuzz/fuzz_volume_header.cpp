// SPDX-License-Identifier: GPL-3.0-or-later
// libFuzzer target: every volume format fovea reads, through its reader
// wrapper (header, then data). The first byte picks the file name's
// extension, the rest is the file. Refusals (InputError) are the expected
// outcome for garbage; crashes, hangs, leaks and huge allocations are bugs.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "tools/common/errors.hpp"
#include "tools/volume_io/volume_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    static const char* extensions[] = {".nrrd", ".nhdr", ".mha", ".mhd"};
    static const std::filesystem::path dir = [] {
        auto d = std::filesystem::temp_directory_path() / ("fovea-fuzz-" + std::to_string(getpid()));
        std::filesystem::create_directories(d);
        return d;
    }();
    const std::filesystem::path file = dir / (std::string("input") + extensions[data[0] % 4]);
    {
        std::ofstream out(file, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(data + 1), std::streamsize(size - 1));
    }
    try {
        fovea::io::read_volume_info(file.string());
        fovea::io::read_volume(file.string(), 0.0, 2);  // 2 threads: the chunked gzip and zlib paths too
    } catch (const fovea::InputError&) {
    } catch (const fovea::UsageError&) {
    }
    std::filesystem::remove(file);
    return 0;
}
