// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Memory budgets (--max-memory): sizes as users write them, the machine's
// physical memory as the default, and the refusal before any data is read.
#include <string>

namespace fovea {

double physical_memory_bytes();
// This process's resident memory now (VmRSS): the libraries' share of a tool's peak.
double resident_memory_bytes();
// "8G", "512M", "1.5T", "4096K", or bytes; UsageError naming `option` otherwise.
double parse_memory_size(const std::string& text, const std::string& option);
// Whole MiB, rounded up: the number reports and messages give.
double mib_rounded_up(double bytes);
// "123 MiB"
std::string mib_text(double bytes);

}  // namespace fovea
