// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/common/memory_budget.hpp"

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "tools/common/errors.hpp"

namespace fovea {

double physical_memory_bytes() { return double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGE_SIZE)); }

double resident_memory_bytes() {
    std::ifstream status("/proc/self/status");
    for (std::string line; std::getline(status, line);)
        if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) * 1024.0;  // kB
    return 0.0;
}

double parse_memory_size(const std::string& text, const std::string& option) {
    const std::string expected = option + ": expected a size such as 8G or 512M, not '" + text + "'";
    // Decimal digits only (stod would also take hex and "inf"), then a binary unit in any case.
    std::size_t used = 0;
    while (used < text.size() && (std::isdigit(static_cast<unsigned char>(text[used])) || text[used] == '.')) ++used;
    double value = 0.0;
    try {
        if (used == 0) throw UsageError(expected);
        value = std::stod(text.substr(0, used));
    } catch (const std::exception&) {
        throw UsageError(expected);
    }
    std::string unit;
    for (char c : text.substr(used))
        if (c != ' ') unit += char(std::toupper(static_cast<unsigned char>(c)));
    const double k = 1024.0;
    const double scale = unit.empty() || unit == "B"                     ? 1.0
                         : unit == "K" || unit == "KB" || unit == "KIB" ? k
                         : unit == "M" || unit == "MB" || unit == "MIB" ? k * k
                         : unit == "G" || unit == "GB" || unit == "GIB" ? k * k * k
                         : unit == "T" || unit == "TB" || unit == "TIB" ? k * k * k * k
                                                                        : -1.0;
    if (scale < 0.0 || !std::isfinite(value) || !(value > 0.0)) throw UsageError(expected);
    return value * scale;
}

double mib_rounded_up(double bytes) { return std::ceil(bytes / (1024.0 * 1024.0)); }

std::string mib_text(double bytes) {
    char text[32];
    std::snprintf(text, sizeof text, "%.0f MiB", mib_rounded_up(bytes));
    return text;
}

}  // namespace fovea
