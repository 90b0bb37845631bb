// Statistics of a paired comparison of optimisers over epochs (tests/bench/compare): the Wilcoxon
// signed-rank test of paired differences, summary figures over epochs, and the trial at which an epoch
// converged. Pure functions, callable from any thread; nothing here throws.
//
//   WilcoxonResult test = WilcoxonSignedRank(ucl_minus_annealing);  // per-epoch regret differences
//   std::printf("p = %.3g (%s)\n", test.p_value, WilcoxonMethodName(test.method));
//
// Boost.Math (1.74, Debian 12) has no signed-rank test (its statistics/ has t, Anderson-Darling,
// Ljung-Box and runs tests), so it is written here and checked against scipy.stats.wilcoxon
// (tests/golden/make_paired_stats_golden.py).
#pragma once

#include <optional>
#include <vector>

namespace gaitopt::bench {

enum class WilcoxonMethod {
  kExact,   // the null distribution of W+ enumerated (no zero and no tied |difference|, n <= kExactMax)
  kNormal,  // normal approximation with the tie correction, zeros dropped, no continuity correction
  kNone,    // every difference zero (or none given): no test, p_value is NaN
};
const char* WilcoxonMethodName(WilcoxonMethod method);  // "exact", "normal", "none"

struct WilcoxonResult {
  int n = 0;             // non-zero differences, the ones ranked
  int zeros = 0;         // differences equal to zero, dropped ("wilcox" zero method)
  double w_plus = 0.0;   // sum of the ranks of the positive differences (mid-ranks for ties)
  double w_minus = 0.0;  // sum of the ranks of the negative differences
  double statistic = 0.0;  // min(w_plus, w_minus), scipy's two-sided statistic
  double p_value = 0.0;    // two-sided
  double z = 0.0;          // kNormal only: (statistic - n(n+1)/4) / sd
  WilcoxonMethod method = WilcoxonMethod::kNone;
};

// Largest n for which the exact distribution is used (scipy's method="auto" uses the same bound).
inline constexpr int kWilcoxonExactMax = 50;

// Two-sided Wilcoxon signed-rank test that the differences are symmetric about zero. Zeros are dropped
// (scipy's zero_method="wilcox"). With n <= kWilcoxonExactMax and no ties among |d| the p-value is exact:
// 2 min(P(W+ <= w), P(W+ >= w)) under the null, clipped to 1 (1 when w is the centre), as
// scipy.stats.wilcoxon(d, method="exact"). Otherwise, or when there were zeros, it is the normal
// approximation with the tie correction and no continuity correction, as
// scipy.stats.wilcoxon(d, method="approx"). Ties and zeros are exact comparisons of the doubles.
WilcoxonResult WilcoxonSignedRank(const std::vector<double>& differences);

// P(W+ = w) for w = 0 .. n(n+1)/2 under the null hypothesis (each rank's sign a fair coin), by dynamic
// programming over the ranks 1..n. Requires 0 <= n <= kWilcoxonExactMax.
std::vector<double> WilcoxonNullDistribution(int n);

// Summary figures; NaN for an empty list (Sd: 0 for fewer than two values, the n - 1 form otherwise).
double Mean(const std::vector<double>& values);
double Sd(const std::vector<double>& values);
double Median(const std::vector<double>& values);  // the mean of the middle two for an even count

// The first trial (1-based) of the first run of `run` consecutive proposals of the same gait: proposal
// i equals proposal i - 1 when every coordinate differs by at most `tolerance` (0 for grid arms, which are
// exact; 1e-9 for off-grid methods). nullopt when no such run occurs. Requires run >= 1.
std::optional<int> ConvergenceTrial(const std::vector<std::vector<double>>& proposals, int run, double tolerance);

}  // namespace gaitopt::bench
