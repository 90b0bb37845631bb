#include "plot/plots.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include "gait/cost.h"

namespace gaitopt::plot {
namespace {

using nlohmann::json;

Result<std::vector<double>> Numbers(const json& object, const char* key, const std::string& what) {
  if (!object.is_object() || !object.contains(key) || !object.at(key).is_array())
    return Status::InvalidArgument(what + " has no " + key);
  std::vector<double> values;
  values.reserve(object.at(key).size());
  for (const json& value : object.at(key)) {
    if (!value.is_number()) return Status::InvalidArgument(what + ": " + key + " holds a non-number");
    values.push_back(value.get<double>());
  }
  return values;
}

Result<double> NumberAt(const json& object, const char* key, const std::string& what) {
  if (!object.is_object() || !object.contains(key) || !object.at(key).is_number())
    return Status::InvalidArgument(what + " has no number " + key);
  return object.at(key).get<double>();
}

// The stored trace of a "trace" answer.
Result<Trace> TraceOf(const json& answer) {
  if (!answer.contains("trace")) return Status::InvalidArgument("the answer holds no trace");
  const json& stored = answer.at("trace");
  Trace trace;
  Result<double> rate = NumberAt(stored, "sample_rate_hz", "the trace");
  if (!rate.ok()) return rate.status();
  trace.sample_rate_hz = *rate;
  for (auto [key, out] : {std::pair{"t_s", &trace.t_s}, std::pair{"z_m", &trace.z_m}, std::pair{"x_m", &trace.x_m},
                          std::pair{"y_m", &trace.y_m}}) {
    Result<std::vector<double>> values = Numbers(stored, key, "the trace");
    if (!values.ok()) return values.status();
    *out = std::move(values).value();
  }
  return trace;
}

// "trial 12 (#3) of study qrhex": the trial as its plots name it.
std::string TrialName(const json& answer) {
  const json& trial = answer.value("trial", json::object());
  return "trial " + trial.value("id", json(0)).dump() + " (#" + trial.value("seq", json(0)).dump() + ") of study " +
         answer.value("study", std::string("?"));
}

// "duty 0.55, sweep_rad 1.2, offset_rad 0.1": a trial's point in its space order.
std::string Point(const json& answer) {
  std::string text;
  const json& trial = answer.value("trial", json::object());
  const json parameters = trial.value("parameters", json::object());
  for (const json& name : answer.value("parameter_names", json::array())) {
    if (!name.is_string() || !parameters.contains(name.get<std::string>())) continue;
    if (!text.empty()) text += ", ";
    text += name.get<std::string>() + " " + Number(parameters.at(name.get<std::string>()).get<double>());
  }
  return text;
}

std::string CostText(const json& trial) {
  return trial.contains("cost") && trial.at("cost").is_number()
             ? "cost " + Number(trial.at("cost").get<double>()) + " (lower is better)"
             : "no cost (" + trial.value("state", std::string("?")) + ")";
}

struct Scored {
  HeightSpectrum spectrum;
  double frequency_hz = 0.0;
};

Result<Scored> SpectrumOfAnswer(const json& answer) {
  Result<Trace> trace = TraceOf(answer);
  if (!trace.ok()) return trace.status();
  const json& gait = answer.value("gait", json::object());
  const json& settings_json = answer.value("cost_settings", json::object());
  Result<double> frequency = NumberAt(gait, "frequency_hz", "the gait");
  if (!frequency.ok()) return frequency.status();
  CostSettings settings;
  for (auto [key, out] : {std::pair{"alpha", &settings.alpha}, std::pair{"window_hz", &settings.window_hz},
                          std::pair{"settle_s", &settings.settle_s}}) {
    Result<double> value = NumberAt(settings_json, key, "the cost settings");
    if (!value.ok()) return value.status();
    *out = *value;
  }
  Result<double> harmonics = NumberAt(settings_json, "harmonics", "the cost settings");
  if (!harmonics.ok()) return harmonics.status();
  settings.harmonics = static_cast<int>(*harmonics);
  Result<HeightSpectrum> spectrum = SpectrumOfTrace(*trace, *frequency, settings);
  if (!spectrum.ok()) return spectrum.status().Prefixed(TrialName(answer) + ": ");
  return Scored{std::move(spectrum).value(), *frequency};
}

Line SpectrumLine(const HeightSpectrum& spectrum, double up_to_hz, const std::string& name, const std::string& colour) {
  Line line{name, {}, {}, colour};
  for (std::size_t k = 0; k < spectrum.magnitude.size(); ++k) {
    const double at_hz = static_cast<double>(k) * spectrum.bin_hz;
    if (at_hz > up_to_hz) break;
    line.x.push_back(at_hz);
    line.y.push_back(spectrum.magnitude[k]);
  }
  return line;
}

double ScoreOf(const HeightSpectrum& spectrum) {
  double score = 0.0;
  for (const HarmonicWindow& window : spectrum.windows) score += window.contribution;
  return score;
}

}  // namespace

Result<Figure> TraceFigure(const json& answer) {
  Result<Trace> trace = TraceOf(answer);
  if (!trace.ok()) return trace.status();
  const json& trial = answer.value("trial", json::object());
  const json& settings = answer.value("cost_settings", json::object());
  Figure figure;
  figure.title = "Body height and track of " + TrialName(answer);
  figure.subtitle = Point(answer) + "; " + CostText(trial);
  const double settle_s = settings.value("settle_s", 0.0);
  for (auto [values, label, name, colour] :
       {std::tuple{&trace->z_m, "height z (m)", "z", "#1f77b4"}, std::tuple{&trace->x_m, "forward x (m)", "x", "#2ca02c"},
        std::tuple{&trace->y_m, "lateral y (m)", "y", "#9467bd"}}) {
    Panel panel;
    panel.x_label = "time since the trial started (s)";
    panel.y_label = label;
    panel.lines.push_back({name, trace->t_s, *values, colour});
    panel.vlines.push_back({settle_s, "settle " + Number(settle_s) + " s"});
    figure.panels.push_back(std::move(panel));
  }
  figure.panels.front().note = "Samples before the settle time (dashed) are not scored.";
  return figure;
}

Result<Figure> FftFigure(const json& answer, const json* compare) {
  Result<Scored> first = SpectrumOfAnswer(answer);
  if (!first.ok()) return first.status();
  const HeightSpectrum& spectrum = first->spectrum;
  // Up to one driving frequency past the last window (or Nyquist).
  const double up_to_hz = spectrum.windows.back().high_hz + first->frequency_hz;
  Panel panel;
  panel.x_label = "frequency (Hz)";
  panel.y_label = "|Z(f)|, FFT of settled height (m)";
  panel.lines.push_back(SpectrumLine(spectrum, up_to_hz, "trial " + answer.at("trial").value("id", json(0)).dump(),
                                     "#1f77b4"));
  for (const HarmonicWindow& window : spectrum.windows)
    panel.spans.push_back({window.low_hz, window.high_hz,
                           "n=" + std::to_string(window.n) + "  max/mean " + Number(window.contribution, 3)});
  Figure figure;
  figure.title = "Height spectrum of " + TrialName(answer);
  figure.subtitle = "S = " + Number(ScoreOf(spectrum)) + " over " + std::to_string(spectrum.windows.size()) +
                    " harmonics of " + Number(first->frequency_hz) + " Hz (windows shaded, +-" +
                    Number(spectrum.windows.front().high_hz - first->frequency_hz) + " Hz); " +
                    CostText(answer.at("trial"));
  if (compare != nullptr) {
    Result<Scored> second = SpectrumOfAnswer(*compare);
    if (!second.ok()) return second.status();
    Line other = SpectrumLine(second->spectrum, up_to_hz, "trial " + compare->at("trial").value("id", json(0)).dump(),
                              "#ff7f0e");
    other.dashed = true;
    panel.lines.push_back(std::move(other));
    const std::string study = answer.value("study", std::string("?"));
    const json& other_trial = compare->at("trial");
    figure.title = compare->value("study", std::string()) == study
                       ? "Height spectra of trials " + answer.at("trial").value("id", json(0)).dump() + " and " +
                             other_trial.value("id", json(0)).dump() + " of study " + study
                       : "Height spectra of " + TrialName(answer) + " and " + TrialName(*compare);
    figure.subtitle += "; compared: S = " + Number(ScoreOf(second->spectrum)) + ", " + CostText(compare->at("trial"));
  }
  figure.panels.push_back(std::move(panel));
  figure.panel_height = 340;
  return figure;
}

Result<Figure> HistoryFigure(const json& answer) {
  if (!answer.contains("trials") || !answer.at("trials").is_array()) return Status::InvalidArgument("the answer holds no trials");
  const std::string study = answer.value("study", std::string("?"));
  Markers completed{"completed", {}, {}, {}, "#1f77b4"};
  Markers failed{"failed or abandoned", {}, {}, {}, "#d62728", /*cross=*/true};
  Line best{"best so far", {}, {}, "#2ca02c"};
  best.step = true;
  double best_cost = std::numeric_limits<double>::infinity();
  double highest = -std::numeric_limits<double>::infinity(), lowest = std::numeric_limits<double>::infinity();
  for (const json& trial : answer.at("trials"))
    if (trial.contains("cost") && trial.at("cost").is_number()) {
      highest = std::max(highest, trial.at("cost").get<double>());
      lowest = std::min(lowest, trial.at("cost").get<double>());
    }
  // Failed trials have no cost: they are drawn along the top of the costs, where nothing else is.
  const double failed_at = std::isfinite(highest) ? highest + 0.05 * std::max(highest - lowest, 1.0) : 0.0;
  for (const json& trial : answer.at("trials")) {
    const double seq = trial.value("seq", 0);
    const std::string state = trial.value("state", std::string());
    const std::string id = "trial " + trial.value("id", json(0)).dump() + " (#" + Number(seq) + ")";
    if (trial.contains("cost") && trial.at("cost").is_number()) {
      const double cost = trial.at("cost").get<double>();
      completed.x.push_back(seq);
      completed.y.push_back(cost);
      completed.labels.push_back(id + ": cost " + Number(cost));
      best_cost = std::min(best_cost, cost);
      best.x.push_back(seq);
      best.y.push_back(best_cost);
    } else if (state == "failed" || state == "abandoned") {
      failed.x.push_back(seq);
      failed.y.push_back(failed_at);
      failed.labels.push_back(id + " " + state + ": " + trial.value("reason", std::string()));
    }
  }
  Panel panel;
  panel.x_label = "trial, in issue order";
  panel.y_label = "cost C = -R (lower is better)";
  panel.markers = {completed};
  if (!failed.x.empty()) panel.markers.push_back(failed);
  panel.lines = {best};
  panel.note = std::to_string(completed.x.size()) + " completed, " + std::to_string(failed.x.size()) +
               " failed or abandoned" + (std::isfinite(best_cost) ? "; best cost " + Number(best_cost) : "");
  Figure figure;
  figure.title = "Cost per trial of study " + study;
  figure.subtitle = "each completed trial's cost, the best so far, and failed trials (crosses, along the top)";
  figure.panels.push_back(std::move(panel));
  figure.panel_height = 360;
  return figure;
}

}  // namespace gaitopt::plot
