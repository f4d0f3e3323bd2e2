// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Numbers as warnings and reasons print them: short enough to read in one line; the reports keep full values.
#include <cstdio>
#include <string>

namespace fovea {

// Two significant digits: "0.43", "1.9e+02".
inline std::string two_digits(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.2g", v);
    return text;
}

// Up to 0.01, without trailing zeros: "4.8", "0.15", "7".
inline std::string hundredths(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.2f", v);
    std::string s = text;
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
    return s;
}

}  // namespace fovea
