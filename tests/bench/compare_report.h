// What tests/bench/compare reports from its epochs: per method the cumulative regret, convergence and
// specific-resistance figures, per pair of methods the paired wins and the Wilcoxon signed-rank test of
// the per-epoch differences of cumulative regret at the last trial, as a Markdown table and as JSON.
// Pure functions over finished epochs; nothing here throws.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/study.h"
#include "tests/bench/bench_trials.h"
#include "tests/bench/paired_stats.h"

namespace gaitopt::bench {

// One epoch of one method, as compare runs it.
struct Epoch {
  std::string method;
  int index = 0;
  std::uint64_t optimizer_seed = 0;
  std::vector<Trial> log;  // every trial in order, failures included
  gaitopt::Point end_gait;
  std::vector<Trial> start_validation, end_validation;
  int failures = 0;
  bool stopped_early = false;  // the optimiser stopped proposing before the epoch's end
  std::string error;
  double build_seconds = 0.0;       // making the optimiser (for ucl: fitting its prior)
  std::string hyperparameters_json;      // ucl only: its model when built, as UclOptimizer::HyperparametersJson
  std::string end_hyperparameters_json;  // ucl only: its model after the epoch's last trial
  std::vector<double> cumulative;   // regret after each completed trial
  std::optional<int> convergence_trial;  // first trial of the first run of proposals of one gait
};

struct ConvergenceRule {
  int run = 5;       // proposals of the same gait in a row
  int by_trial = 12;  // "converged within": the run starts at or before this trial
  double tolerance = 1e-9;  // coordinates closer than this are the same gait (off-grid methods)
};

// Sets each epoch's convergence_trial from its proposals (the gaits of its log, failed trials included).
void SetConvergence(const ConvergenceRule& rule, std::vector<Epoch>* epochs);

// The paired comparison of `method` against `other` over the epoch indices both ran.
struct PairedComparison {
  std::string method, other;
  int pairs = 0, wins = 0, losses = 0, ties = 0;  // wins: method's regret at the last trial is lower
  double median_difference = 0.0;                // of method's minus other's
  WilcoxonResult wilcoxon;
};
PairedComparison ComparePaired(const std::vector<Epoch>& epochs, const std::string& method, const std::string& other,
                               int trials);

// Per-method figures over its epochs.
struct MethodSummary {
  std::string method;
  std::vector<double> regret_mid, regret_end;  // cumulative regret at min(10, trials) and at trials
  std::vector<double> sr_start, sr_end, sr_change_percent;  // epochs with both SR values
  std::vector<double> convergence_trials;                   // of the epochs that converged
  int epochs = 0, converged_by = 0;  // converged_by: epochs converged at or before rule.by_trial
};
MethodSummary Summarise(const std::vector<Epoch>& epochs, const std::string& method, int trials,
                        const ConvergenceRule& rule);

// The specific resistance that handing over the reference's gait gives: per epoch, its SR (at_reference,
// by epoch index) and its change against that epoch's start SR, both measured on the epoch's validation
// robot. What a method that found the best arm would report in the SR columns.
struct ReferenceSr {
  std::vector<double> sr, change_percent;  // epochs with both SR values
};
ReferenceSr SummariseReferenceSr(const std::vector<Epoch>& epochs, const std::vector<std::vector<Trial>>& at_reference);
// "\nthe reference's gait handed over instead ...: SR m ± sd, SR % change median ..., mean ...\n", or "" without epochs.
std::string ReferenceSrLine(const ReferenceSr& summary, int validation_trials);
// {"epochs", "sr": [...], "sr_change_percent_median", "sr_change_percent_mean", "sr_change_percent_sd"}.
nlohmann::ordered_json ReferenceSrJson(const ReferenceSr& summary);

// The Markdown table: one row per method, a "wins vs M (p)" column per method.
std::string MarkdownTable(const std::vector<MethodSummary>& summaries, const std::vector<PairedComparison>& pairs,
                          int trials, const ConvergenceRule& rule);

// One method's JSON: its curves, summary figures, paired comparisons and every epoch with every trial.
nlohmann::ordered_json MethodJson(const gaitopt::StudyConfig& config, const MethodSummary& summary,
                                  const std::vector<PairedComparison>& pairs, const std::vector<Epoch>& epochs,
                                  int trials);

nlohmann::ordered_json PointJson(const gaitopt::StudyConfig& config, const gaitopt::Point& point);

}  // namespace gaitopt::bench
