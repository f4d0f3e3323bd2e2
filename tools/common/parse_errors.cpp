// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/common/parse_errors.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>

namespace fovea::cli {
namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diagonal = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t above = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
            diagonal = above;
        }
    }
    return row[b.size()];
}

// The deepest subcommand the user chose (its options are the ones a typo was meant for).
const CLI::App& chosen(const CLI::App& app) {
    for (const CLI::App* sub : app.get_subcommands())
        if (sub->parsed()) return chosen(*sub);
    return app;
}

std::vector<std::string> long_option_names(const CLI::App& app) {
    std::vector<std::string> names;
    for (const CLI::Option* option : app.get_options())
        for (const std::string& name : option->get_lnames()) names.push_back("--" + name);
    return names;
}

std::string with_suggestion(const std::string& what, const std::string& word, const std::vector<std::string>& names) {
    const std::string near = closest_name(word, names);
    return what + " '" + word + "'" + (near.empty() ? "" : " (did you mean " + near + "?)");
}

}  // namespace

std::string closest_name(const std::string& word, const std::vector<std::string>& candidates) {
    std::string best;
    std::size_t best_distance = std::max<std::size_t>(1, word.size() / 3) + 1;
    for (const std::string& c : candidates) {
        const std::size_t d = edit_distance(word, c);
        if (d < best_distance) best = c, best_distance = d;
    }
    return best;
}

std::string explain_parse_error(const CLI::App& app, const CLI::Error& error) {
    const CLI::App& here = chosen(app);
    const std::vector<std::string> extras = here.remaining();
    const bool unexpected = dynamic_cast<const CLI::ExtrasError*>(&error) != nullptr;
    // A subcommand is required and the first word is not one of them: name it.
    std::vector<std::string> commands;
    for (const CLI::App* sub : app.get_subcommands({})) commands.push_back(sub->get_name());
    if (!unexpected && !commands.empty() && app.get_subcommands().empty() && !extras.empty() &&
        extras.front().rfind("-", 0) != 0) {
        std::string all;
        for (const std::string& c : commands) all += (all.empty() ? "" : ", ") + c;
        return with_suggestion("unknown command", extras.front(), commands) + "; the commands are " + all;
    }
    if (!unexpected && !commands.empty() && app.get_subcommands().empty() && extras.empty()) {
        std::string all;
        for (const std::string& c : commands) all += (all.empty() ? "" : ", ") + c;
        return "a command is required: " + all;
    }
    if (!unexpected) return error.what();
    for (const std::string& word : extras)
        if (word.rfind("--", 0) == 0) return with_suggestion("unknown option", word.substr(0, word.find('=')), long_option_names(here));
    for (const std::string& word : extras)
        if (word.size() > 1 && word[0] == '-' && !std::isdigit(static_cast<unsigned char>(word[1])) && word[1] != '.')
            return "unknown option '" + word + "'";
    return "unexpected argument" + std::string(extras.size() > 1 ? "s" : "") + " '" +
           [&] {
               std::string text;
               for (const std::string& w : extras) text += (text.empty() ? "" : " ") + w;
               return text;
           }() + "'";
}

}  // namespace fovea::cli
