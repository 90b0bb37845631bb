#include "tests/bench/compare_report.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

namespace gaitopt::bench {
namespace {

using Json = nlohmann::ordered_json;

// "mean ± sd" with the mean in `format` (which may force a sign) and the sd in the same precision.
std::string PlusMinus(const std::vector<double>& values, const char* format) {
  if (values.empty()) return "n/a";
  char mean[48], sd[48];
  std::snprintf(mean, sizeof(mean), format, Mean(values));
  std::string sd_format = format;
  if (std::size_t sign = sd_format.find('+'); sign != std::string::npos) sd_format.erase(sign, 1);
  std::snprintf(sd, sizeof(sd), sd_format.c_str(), Sd(values));
  return std::string(mean) + " ± " + sd;
}

std::string Format(const char* format, double value) {
  if (std::isnan(value)) return "n/a";
  char text[48];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}

Json OptionalJson(const std::optional<double>& value) { return value ? Json(*value) : Json(nullptr); }

Json TrialsJson(const gaitopt::StudyConfig& config, const std::vector<Trial>& log) {
  Json trials = Json::array();
  for (const Trial& trial : log) {
    trials.push_back({{"gait", PointJson(config, trial.point)},
                      {"cost", OptionalJson(trial.cost)},
                      {"specific_resistance", OptionalJson(trial.specific_resistance)}});
    if (trial.imu_cost) trials.back()["imu_cost"] = *trial.imu_cost;
  }
  return trials;
}

// The capture costs of a validation session (null for a failed trial).
Json CostsJson(const std::vector<Trial>& session) {
  Json costs = Json::array();
  for (const Trial& trial : session) costs.push_back(OptionalJson(trial.cost));
  return costs;
}

Json EpochJson(const gaitopt::StudyConfig& config, const Epoch& epoch) {
  Json out = {{"epoch", epoch.index},
              {"optimizer_seed", epoch.optimizer_seed},
              {"build_seconds", epoch.build_seconds},
              {"cumulative_regret", epoch.cumulative},
              {"convergence_trial", epoch.convergence_trial ? Json(*epoch.convergence_trial) : Json(nullptr)},
              {"end_gait", PointJson(config, epoch.end_gait)},
              {"sr_start", OptionalJson(MeanSpecificResistance(epoch.start_validation))},
              {"sr_end", OptionalJson(MeanSpecificResistance(epoch.end_validation))},
              {"end_validation_costs", CostsJson(epoch.end_validation)},
              {"failures", epoch.failures},
              {"stopped_early", epoch.stopped_early}};
  if (!epoch.hyperparameters_json.empty()) out["ucl_hyperparameters"] = Json::parse(epoch.hyperparameters_json);
  if (!epoch.end_hyperparameters_json.empty())
    out["ucl_hyperparameters_end"] = Json::parse(epoch.end_hyperparameters_json);
  out["trials"] = TrialsJson(config, epoch.log);
  return out;
}

Json PairedJson(const PairedComparison& pair) {
  const WilcoxonResult& w = pair.wilcoxon;
  return {{"pairs", pair.pairs},
          {"wins", pair.wins},
          {"losses", pair.losses},
          {"ties", pair.ties},
          {"median_regret_difference", pair.median_difference},
          {"wilcoxon",
           {{"test", "two-sided signed-rank of the per-epoch regret differences, zeros dropped"},
            {"method", WilcoxonMethodName(w.method)},
            {"n", w.n},
            {"zeros", w.zeros},
            {"w_plus", w.w_plus},
            {"w_minus", w.w_minus},
            {"statistic", w.statistic},
            {"p_value", std::isnan(w.p_value) ? Json(nullptr) : Json(w.p_value)}}}};
}

}  // namespace

Json PointJson(const gaitopt::StudyConfig& config, const gaitopt::Point& point) {
  Json out = Json::object();
  for (std::size_t i = 0; i < point.size() && i < config.space.size(); ++i) out[config.space[i].name] = point[i];
  return out;
}

void SetConvergence(const ConvergenceRule& rule, std::vector<Epoch>* epochs) {
  for (Epoch& epoch : *epochs) {
    std::vector<std::vector<double>> proposals;
    for (const Trial& trial : epoch.log) proposals.push_back(trial.point);
    epoch.convergence_trial = ConvergenceTrial(proposals, rule.run, rule.tolerance);
  }
}

PairedComparison ComparePaired(const std::vector<Epoch>& epochs, const std::string& method, const std::string& other,
                               int trials) {
  std::map<int, double> mine, theirs;
  for (const Epoch& epoch : epochs) {
    if (static_cast<int>(epoch.cumulative.size()) < trials) continue;
    if (epoch.method == method) mine[epoch.index] = epoch.cumulative[static_cast<std::size_t>(trials - 1)];
    if (epoch.method == other) theirs[epoch.index] = epoch.cumulative[static_cast<std::size_t>(trials - 1)];
  }
  PairedComparison pair{method, other, 0, 0, 0, 0, 0.0, {}};
  std::vector<double> differences;
  for (const auto& [index, regret] : mine) {
    const auto found = theirs.find(index);
    if (found == theirs.end()) continue;
    const double difference = regret - found->second;
    differences.push_back(difference);
    ++pair.pairs;
    pair.wins += difference < 0.0 ? 1 : 0;
    pair.losses += difference > 0.0 ? 1 : 0;
    pair.ties += difference == 0.0 ? 1 : 0;
  }
  pair.median_difference = Median(differences);
  pair.wilcoxon = WilcoxonSignedRank(differences);
  return pair;
}

MethodSummary Summarise(const std::vector<Epoch>& epochs, const std::string& method, int trials,
                        const ConvergenceRule& rule) {
  MethodSummary summary;
  summary.method = method;
  const auto mid = static_cast<std::size_t>(std::min(10, trials) - 1);
  for (const Epoch& epoch : epochs) {
    if (epoch.method != method || static_cast<int>(epoch.cumulative.size()) < trials) continue;
    ++summary.epochs;
    summary.regret_mid.push_back(epoch.cumulative[mid]);
    summary.regret_end.push_back(epoch.cumulative[static_cast<std::size_t>(trials - 1)]);
    if (epoch.convergence_trial) {
      summary.convergence_trials.push_back(*epoch.convergence_trial);
      summary.converged_by += *epoch.convergence_trial <= rule.by_trial ? 1 : 0;
    }
    const std::optional<double> start = MeanSpecificResistance(epoch.start_validation);
    const std::optional<double> end = MeanSpecificResistance(epoch.end_validation);
    if (!start || !end) continue;
    summary.sr_start.push_back(*start);
    summary.sr_end.push_back(*end);
    summary.sr_change_percent.push_back(100.0 * (*end - *start) / *start);
  }
  return summary;
}

ReferenceSr SummariseReferenceSr(const std::vector<Epoch>& epochs, const std::vector<std::vector<Trial>>& at_reference) {
  std::map<int, double> start;
  for (const Epoch& epoch : epochs)
    if (const std::optional<double> sr = MeanSpecificResistance(epoch.start_validation); sr && !start.contains(epoch.index))
      start[epoch.index] = *sr;
  ReferenceSr summary;
  for (std::size_t e = 0; e < at_reference.size(); ++e) {
    const std::optional<double> sr = MeanSpecificResistance(at_reference[e]);
    const auto found = start.find(static_cast<int>(e));
    if (!sr || found == start.end()) continue;
    summary.sr.push_back(*sr);
    summary.change_percent.push_back(100.0 * (*sr - found->second) / found->second);
  }
  return summary;
}

std::string ReferenceSrLine(const ReferenceSr& summary, int validation_trials) {
  if (summary.sr.empty()) return "";
  return "\nthe reference's gait handed over instead (" + std::to_string(validation_trials) +
         " validation trials per epoch, on the start gait's robots): SR " + PlusMinus(summary.sr, "%.2f") +
         ", SR % change median " + Format("%+.1f%%", Median(summary.change_percent)) + ", mean " +
         PlusMinus(summary.change_percent, "%+.1f") + "%\n";
}

Json ReferenceSrJson(const ReferenceSr& summary) {
  const bool any = !summary.sr.empty();
  return {{"epochs", summary.sr.size()},
          {"sr", summary.sr},
          {"sr_change_percent_median", any ? Json(Median(summary.change_percent)) : Json(nullptr)},
          {"sr_change_percent_mean", any ? Json(Mean(summary.change_percent)) : Json(nullptr)},
          {"sr_change_percent_sd", any ? Json(Sd(summary.change_percent)) : Json(nullptr)}};
}

std::string MarkdownTable(const std::vector<MethodSummary>& summaries, const std::vector<PairedComparison>& pairs,
                          int trials, const ConvergenceRule& rule) {
  std::ostringstream table;
  table << "| method | epochs | cumulative regret @" << std::min(10, trials) << " | cumulative regret @" << trials;
  for (const MethodSummary& other : summaries) table << " | wins vs " << other.method << " (p)";
  table << " | converged by " << rule.by_trial << " | median convergence trial | SR start | SR end"
        << " | SR % change median | SR % change mean ± sd |\n|---|---|---|---";
  for (std::size_t i = 0; i < summaries.size() + 6; ++i) table << "|---";
  table << "|\n";
  for (const MethodSummary& s : summaries) {
    table << "| " << s.method << " | " << s.epochs << " | " << PlusMinus(s.regret_mid, "%.1f") << " | "
          << PlusMinus(s.regret_end, "%.1f");
    for (const MethodSummary& other : summaries) {
      table << " | ";
      for (const PairedComparison& pair : pairs)
        if (pair.method == s.method && pair.other == other.method)
          table << pair.wins << "/" << pair.pairs << " (" << Format("%.2g", pair.wilcoxon.p_value) << ")";
      if (other.method == s.method) table << "—";
    }
    table << " | " << s.converged_by << "/" << s.epochs << " | " << Format("%.1f", Median(s.convergence_trials))
          << " | " << PlusMinus(s.sr_start, "%.2f") << " | " << PlusMinus(s.sr_end, "%.2f") << " | "
          << Format("%+.1f%%", Median(s.sr_change_percent)) << " | " << PlusMinus(s.sr_change_percent, "%+.1f") << "% |\n";
  }
  return table.str();
}

Json MethodJson(const gaitopt::StudyConfig& config, const MethodSummary& summary,
                const std::vector<PairedComparison>& pairs, const std::vector<Epoch>& epochs, int trials) {
  std::vector<double> mean, sd;
  for (int t = 0; t < trials; ++t) {
    std::vector<double> at_t;
    for (const Epoch& epoch : epochs)
      if (epoch.method == summary.method && static_cast<int>(epoch.cumulative.size()) > t)
        at_t.push_back(epoch.cumulative[static_cast<std::size_t>(t)]);
    mean.push_back(Mean(at_t));
    sd.push_back(Sd(at_t));
  }
  Json paired = Json::object();
  for (const PairedComparison& pair : pairs)
    if (pair.method == summary.method) paired[pair.other] = PairedJson(pair);
  Json epoch_list = Json::array();
  for (const Epoch& epoch : epochs)
    if (epoch.method == summary.method) epoch_list.push_back(EpochJson(config, epoch));
  return {{"cumulative_regret_mean", mean},
          {"cumulative_regret_sd", sd},
          {"regret_at_end_median", Median(summary.regret_end)},
          {"converged_by", summary.converged_by},
          {"convergence_trial_median", summary.convergence_trials.empty() ? Json(nullptr) : Json(Median(summary.convergence_trials))},
          {"sr_change_percent_median", summary.sr_change_percent.empty() ? Json(nullptr) : Json(Median(summary.sr_change_percent))},
          {"sr_change_percent_mean", summary.sr_change_percent.empty() ? Json(nullptr) : Json(Mean(summary.sr_change_percent))},
          {"sr_change_percent_sd", summary.sr_change_percent.empty() ? Json(nullptr) : Json(Sd(summary.sr_change_percent))},
          {"paired", paired},
          {"epochs", epoch_list}};
}

}  // namespace gaitopt::bench
