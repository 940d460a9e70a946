// "Did you mean": the known word nearest to a mistyped one, for flags, scene keys and preset
// names. Nearness is the optimal-string-alignment distance (insertions, deletions,
// substitutions and swaps of neighbours), so "--sene", "--frmaes" and "viridsi" are all found.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace hv {

size_t edit_distance(const std::string& a, const std::string& b);

// The candidate nearest to `word` when it is near enough to be a typo of it (at most 1 edit
// for words up to 4 characters, 2 up to 8, 3 beyond); the first of equally near ones.
std::optional<std::string> closest_match(const std::string& word,
                                         const std::vector<std::string>& candidates);

// " (did you mean X?)" or "" when nothing is near.
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace hv
