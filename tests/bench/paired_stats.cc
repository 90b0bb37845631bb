#include "tests/bench/paired_stats.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numeric>

namespace gaitopt::bench {
namespace {

// Mid-ranks (1-based) of values, ties sharing the mean of the ranks they span; the sizes of the tie
// groups of more than one go to *tie_sizes.
std::vector<double> MidRanks(const std::vector<double>& values, std::vector<int>* tie_sizes) {
  std::vector<std::size_t> order(values.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  std::vector<double> ranks(values.size());
  for (std::size_t first = 0; first < order.size();) {
    std::size_t last = first;
    while (last + 1 < order.size() && values[order[last + 1]] == values[order[first]]) ++last;
    const double mid_rank = 0.5 * static_cast<double>(first + last) + 1.0;
    for (std::size_t k = first; k <= last; ++k) ranks[order[k]] = mid_rank;
    if (last > first) tie_sizes->push_back(static_cast<int>(last - first + 1));
    first = last + 1;
  }
  return ranks;
}

// Two-sided exact p-value of W+ = w_plus for n ranks, scipy's rule (1 at the centre of the distribution).
double ExactPValue(int n, int w_plus) {
  const std::vector<double> pmf = WilcoxonNullDistribution(n);
  const int top = static_cast<int>(pmf.size()) - 1;
  if (w_plus == top / 2) return 1.0;
  double below = 0.0, above = 0.0;
  for (int w = 0; w <= top; ++w) {
    if (w <= w_plus) below += pmf[w];
    if (w >= w_plus) above += pmf[w];
  }
  return std::clamp(2.0 * std::min(below, above), 0.0, 1.0);
}

}  // namespace

const char* WilcoxonMethodName(WilcoxonMethod method) {
  switch (method) {
    case WilcoxonMethod::kExact: return "exact";
    case WilcoxonMethod::kNormal: return "normal";
    case WilcoxonMethod::kNone: break;
  }
  return "none";
}

std::vector<double> WilcoxonNullDistribution(int n) {
  assert(n >= 0 && n <= kWilcoxonExactMax);
  // counts[w]: the sign patterns of ranks 1..k whose positive ranks sum to w. Every count stays below
  // 2^50, so the doubles hold them exactly and the only rounding is the final division.
  std::vector<double> counts(1, 1.0);
  for (int rank = 1; rank <= n; ++rank) {
    std::vector<double> next(counts.size() + static_cast<std::size_t>(rank), 0.0);
    for (std::size_t w = 0; w < counts.size(); ++w) {
      next[w] += counts[w];
      next[w + static_cast<std::size_t>(rank)] += counts[w];
    }
    counts = std::move(next);
  }
  const double patterns = std::ldexp(1.0, n);
  for (double& count : counts) count /= patterns;
  return counts;
}

WilcoxonResult WilcoxonSignedRank(const std::vector<double>& differences) {
  WilcoxonResult result;
  std::vector<double> nonzero, magnitudes;
  for (double d : differences) {
    if (d == 0.0) {
      ++result.zeros;
      continue;
    }
    nonzero.push_back(d);
    magnitudes.push_back(std::fabs(d));
  }
  result.n = static_cast<int>(nonzero.size());
  if (result.n == 0) {
    result.p_value = NAN;
    return result;
  }
  std::vector<int> tie_sizes;
  const std::vector<double> ranks = MidRanks(magnitudes, &tie_sizes);
  for (std::size_t i = 0; i < nonzero.size(); ++i) (nonzero[i] > 0.0 ? result.w_plus : result.w_minus) += ranks[i];
  result.statistic = std::min(result.w_plus, result.w_minus);
  const double n = result.n;
  if (result.n <= kWilcoxonExactMax && result.zeros == 0 && tie_sizes.empty()) {
    result.method = WilcoxonMethod::kExact;
    result.p_value = ExactPValue(result.n, static_cast<int>(std::lround(result.w_plus)));
    return result;
  }
  // Normal approximation; each tie group of t removes t(t^2 - 1)/48 from the variance n(n+1)(2n+1)/24.
  double variance_24 = n * (n + 1.0) * (2.0 * n + 1.0);
  for (int t : tie_sizes) variance_24 -= 0.5 * t * (static_cast<double>(t) * t - 1.0);
  const double sd = std::sqrt(variance_24 / 24.0);
  result.method = WilcoxonMethod::kNormal;
  result.z = (result.statistic - n * (n + 1.0) / 4.0) / sd;
  result.p_value = std::erfc(std::fabs(result.z) / std::sqrt(2.0));  // 2 P(Z > |z|)
  return result;
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return NAN;
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

double Sd(const std::vector<double>& values) {
  if (values.empty()) return NAN;
  if (values.size() < 2) return 0.0;
  const double mean = Mean(values);
  double sum = 0.0;
  for (double value : values) sum += (value - mean) * (value - mean);
  return std::sqrt(sum / static_cast<double>(values.size() - 1));
}

double Median(const std::vector<double>& values) {
  if (values.empty()) return NAN;
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  const std::size_t half = sorted.size() / 2;
  return sorted.size() % 2 == 1 ? sorted[half] : 0.5 * (sorted[half - 1] + sorted[half]);
}

std::optional<int> ConvergenceTrial(const std::vector<std::vector<double>>& proposals, int run, double tolerance) {
  assert(run >= 1);
  auto same = [&](const std::vector<double>& a, const std::vector<double>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t k = 0; k < a.size(); ++k)
      if (!(std::fabs(a[k] - b[k]) <= tolerance)) return false;
    return true;
  };
  int length = 0;
  for (std::size_t i = 0; i < proposals.size(); ++i) {
    length = (i > 0 && same(proposals[i], proposals[i - 1])) ? length + 1 : 1;
    if (length == run) return static_cast<int>(i) - run + 2;  // 1-based first trial of the run
  }
  return std::nullopt;
}

}  // namespace gaitopt::bench
