// Small string helpers shared by the config system and the CLI.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace hcp {

/// Levenshtein distance (insertions, deletions, substitutions all cost 1).
int edit_distance(std::string_view a, std::string_view b);

/// The candidate closest to `word` when it is plausibly a typo of it (distance <= max(2, |word|/3)),
/// else "". Used for "did you mean" hints.
std::string closest_match(std::string_view word, const std::vector<std::string>& candidates);

/// " (did you mean 'x'?)" or "" when nothing is close.
std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates);

/// Collapses a possibly multi-line message into one line (newlines become "; ").
std::string one_line(std::string_view message);

/// Joins items with a separator.
std::string join(const std::vector<std::string>& items, std::string_view separator);

}  // namespace hcp
