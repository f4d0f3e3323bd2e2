// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// "1 output", "3 outputs": counts in messages with the noun in the number they need.
#include <cstddef>
#include <string>

namespace fovea {

inline std::string counted(std::size_t n, const std::string& noun) {
    return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}

}  // namespace fovea
