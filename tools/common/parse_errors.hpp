// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Command-line parse errors in words a user can act on: an unknown option or command is named, with the
// closest one the program has ("unknown option '--spacnig' (did you mean --spacing?)"), instead of CLI11's
// "The following arguments were not expected: 1 --spacnig". Other errors keep CLI11's text.
#include <string>
#include <vector>

namespace CLI {
class App;
class Error;
}  // namespace CLI

namespace fovea::cli {

std::string explain_parse_error(const CLI::App& app, const CLI::Error& error);
// The candidate closest to `word` by edit distance, if close enough to be a typo of it (distance at most
// max(1, length / 3)); empty otherwise.
std::string closest_name(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace fovea::cli
