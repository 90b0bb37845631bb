// Suggestions for a mistyped word (a command, a flag, a study name): the candidates closest to it by edit
// distance, when close enough to be what was meant. Header-only; Debian's libraries offer no edit
// distance (Boost has none), and this one is a dozen lines.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

namespace gaitopt {

// Edit distance with transpositions (optimal string alignment): insertions, deletions, substitutions and
// swaps of two neighbouring characters ("--cvs" for "--csv"), each 1.
inline std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i)
    for (std::size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

// The candidates nearest to `word` (at most a third of its length away, at least 1, or one it starts or
// is the start of), best first, at most `count`.
inline std::vector<std::string> NearestNames(const std::string& word, const std::vector<std::string>& candidates,
                                             std::size_t count = 3) {
  const std::size_t limit = std::max<std::size_t>(1, word.size() / 3);
  std::vector<std::pair<std::size_t, std::string>> near;
  for (const std::string& candidate : candidates) {
    if (candidate == word) continue;
    const std::size_t distance = EditDistance(word, candidate);
    const bool prefix = !word.empty() && (candidate.rfind(word, 0) == 0 || word.rfind(candidate, 0) == 0);
    if (distance <= limit || prefix) near.emplace_back(distance, candidate);
  }
  std::sort(near.begin(), near.end());
  std::vector<std::string> names;
  for (std::size_t i = 0; i < near.size() && i < count; ++i) names.push_back(near[i].second);
  return names;
}

// "; did you mean 'trials'?" (or "'a' or 'b'"), or "" when nothing is near.
inline std::string DidYouMean(const std::string& word, const std::vector<std::string>& candidates) {
  const std::vector<std::string> names = NearestNames(word, candidates);
  if (names.empty()) return "";
  std::string text = "; did you mean ";
  for (std::size_t i = 0; i < names.size(); ++i)
    text += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + ("'" + names[i] + "'");
  return text + "?";
}

}  // namespace gaitopt
