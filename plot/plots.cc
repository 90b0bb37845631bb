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

// An IMU trial's acceleration ("imu" of the answer); nullopt for a trial scored from heights.
Result<std::optional<ImuTrace>> ImuOf(const json& answer) {
  if (!answer.contains("imu")) return std::optional<ImuTrace>();
  const json& stored = answer.at("imu");
  ImuTrace imu;
  Result<double> rate = NumberAt(stored, "sample_rate_hz", "the IMU samples");
  if (!rate.ok()) return rate.status();
  imu.sample_rate_hz = *rate;
  for (auto [key, out] : {std::pair{"t_s", &imu.t_s}, std::pair{"accel_z_mps2", &imu.accel_z_mps2}}) {
    Result<std::vector<double>> values = Numbers(stored, key, "the IMU samples");
    if (!values.ok()) return values.status();
    *out = std::move(values).value();
  }
  return std::optional<ImuTrace>(std::move(imu));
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
  // Written by every query since the taper became a setting; a trace JSON from before it is untapered.
  if (const auto taper = settings_json.find("taper"); taper != settings_json.end()) {
    const std::optional<Taper> known = taper->is_string() ? TaperFromName(taper->get<std::string>()) : std::nullopt;
    if (!known) return Status::InvalidArgument("the cost settings' taper must be \"none\" or \"hann\", got " + taper->dump());
    settings.taper = *known;
  }
  Result<std::optional<ImuTrace>> imu = ImuOf(answer);
  if (!imu.ok()) return imu.status();
  // An IMU trial's spectrum is the one its cost was scored from: the height's, from the acceleration.
  Result<HeightSpectrum> spectrum =
      imu->has_value()
          ? SpectrumOfAcceleration((*imu)->t_s, (*imu)->accel_z_mps2, (*imu)->sample_rate_hz, *frequency, settings)
          : SpectrumOfTrace(*trace, *frequency, settings);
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
  Result<std::optional<ImuTrace>> imu = ImuOf(answer);
  if (!imu.ok()) return imu.status();
  for (auto [times, values, label, name, colour] :
       {std::tuple{&trace->t_s, &trace->z_m, "height z (m)", "z", "#1f77b4"},
        std::tuple{&trace->t_s, &trace->x_m, "forward x (m)", "x", "#2ca02c"},
        std::tuple{&trace->t_s, &trace->y_m, "lateral y (m)", "y", "#9467bd"}}) {
    // An IMU trial has no heights: its vertical acceleration takes the height's panel.
    if (values == &trace->z_m && imu->has_value()) {
      times = &(*imu)->t_s;
      values = &(*imu)->accel_z_mps2;
      label = "vertical acceleration, IMU (m/s^2)";
      name = "a_z";
    }
    if (values->empty()) continue;  // a robot without motion capture records no track
    Panel panel;
    panel.x_label = "time since the trial started (s)";
    panel.y_label = label;
    panel.lines.push_back({name, *times, *values, colour});
    panel.vlines.push_back({settle_s, "settle " + Number(settle_s) + " s"});
    figure.panels.push_back(std::move(panel));
  }
  if (figure.panels.empty()) return Status::InvalidArgument(TrialName(answer) + " has neither heights, a track nor IMU samples");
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

Result<Figure> RegretFigure(const json& answer) {
  if (!answer.contains("trials") || !answer.at("trials").is_array() || !answer.contains("reference"))
    return Status::InvalidArgument("the answer holds no regret");
  const json& reference = answer.at("reference");
  Line per_trial{"r_t = C(trial) - C*", {}, {}, "#d62728"};
  Line cumulative{"cumulative regret", {}, {}, "#1f77b4"};
  for (const json& trial : answer.at("trials")) {
    if (!trial.value("regret", json()).is_number()) continue;
    const double t = trial.value("t", 0.0);
    per_trial.x.push_back(t);
    per_trial.y.push_back(trial.at("regret").get<double>());
    cumulative.x.push_back(t);
    cumulative.y.push_back(trial.at("cumulative_regret").get<double>());
  }
  Figure figure;
  figure.title = "Regret of study " + answer.value("study", std::string("?"));
  figure.subtitle = "against " +
                    std::string(reference.value("kind", std::string()) == "given" ? "the given cost C* = "
                                                                                  : "the best mean cost known, C* = ") +
                    (reference.value("cost", json()).is_number() ? Number(reference.at("cost").get<double>()) : "?");
  Panel first;
  first.x_label = "completed trial t";
  first.y_label = "per-trial regret (cost units)";
  first.lines = {per_trial};
  Panel second;
  second.x_label = "completed trial t";
  second.y_label = "cumulative regret (cost units)";
  second.lines = {cumulative};
  figure.panels = {first, second};
  return figure;
}

Result<Figure> PosteriorFigure(const json& answer, const std::string& x_name, const std::string& y_name) {
  if (!answer.contains("arms") || !answer.at("arms").is_array() || !answer.contains("best_mean") ||
      !answer.contains("parameters"))
    return Status::InvalidArgument("the answer holds no posterior");
  std::vector<std::string> names;
  for (const json& name : answer.at("parameters")) names.push_back(name.get<std::string>());
  if (names.empty()) return Status::InvalidArgument("the posterior has no parameters");
  const json& best = answer.at("best_mean").at("parameters");
  // The arms through the best-mean arm along `free` (every other parameter at the best arm's value).
  const auto through_best = [&](const std::vector<std::string>& free) {
    std::vector<const json*> arms;
    for (const json& arm : answer.at("arms")) {
      bool on = true;
      for (const std::string& name : names)
        if (std::find(free.begin(), free.end(), name) == free.end() &&
            arm.at("parameters").at(name).get<double>() != best.at(name).get<double>())
          on = false;
      if (on) arms.push_back(&arm);
    }
    return arms;
  };
  Figure figure;
  figure.title = "Posterior of study " + answer.value("study", std::string("?")) + " after " +
                 answer.value("trial_count", json(0)).dump() + " observations";
  figure.subtitle = "mean cost (lower is better) +-2 sd through the best-mean arm " +
                    answer.at("best_mean").value("arm", json(0)).dump() + ", the other parameters held there";
  for (const std::string& name : names) {
    std::vector<const json*> arms = through_best({name});
    std::sort(arms.begin(), arms.end(), [&](const json* a, const json* b) {
      return a->at("parameters").at(name).get<double>() < b->at("parameters").at(name).get<double>();
    });
    Line mean{"mean cost", {}, {}, "#1f77b4"};
    Band band{"+-2 sd", {}, {}, {}, "#1f77b4"};
    Markers observed{"observed arms", {}, {}, {}, "#d62728"};
    for (const json* arm : arms) {
      const double x = arm->at("parameters").at(name).get<double>();
      const double cost = arm->at("mean_cost").get<double>(), sd = arm->at("sd_reward").get<double>();
      mean.x.push_back(x);
      mean.y.push_back(cost);
      band.x.push_back(x);
      band.low.push_back(cost - 2 * sd);
      band.high.push_back(cost + 2 * sd);
      if (arm->value("observations", 0) > 0) {
        observed.x.push_back(x);
        observed.y.push_back(cost);
        observed.labels.push_back(arm->at("observations").dump() + " observation(s)");
      }
    }
    Panel panel;
    panel.x_label = name;
    panel.y_label = "posterior mean cost";
    panel.lines = {mean};
    panel.bands = {band};
    if (!observed.x.empty()) panel.markers = {observed};
    panel.vlines = {{best.at(name).get<double>(), "best mean"}};
    figure.panels.push_back(std::move(panel));
  }
  if (names.size() >= 2) {
    const std::string x = x_name.empty() ? names[0] : x_name, y = y_name.empty() ? names[1] : y_name;
    for (const std::string& axis : {x, y})
      if (std::find(names.begin(), names.end(), axis) == names.end())
        return Status::InvalidArgument("the study has no parameter '" + axis + "'" + "");
    if (x == y) return Status::InvalidArgument("the heat map needs two different parameters, not " + x + " twice");
    const std::vector<const json*> arms = through_best({x, y});
    std::vector<double> xs, ys;
    for (const json* arm : arms) {
      xs.push_back(arm->at("parameters").at(x).get<double>());
      ys.push_back(arm->at("parameters").at(y).get<double>());
    }
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
    std::sort(ys.begin(), ys.end());
    ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
    const double w = xs.size() > 1 ? (xs.back() - xs.front()) / static_cast<double>(xs.size() - 1) : 1.0;
    const double h = ys.size() > 1 ? (ys.back() - ys.front()) / static_cast<double>(ys.size() - 1) : 1.0;
    Panel map;
    map.x_label = x;
    map.y_label = y;
    map.value_label = "posterior mean cost";
    for (const json* arm : arms)
      map.cells.push_back({arm->at("parameters").at(x).get<double>(), arm->at("parameters").at(y).get<double>(), w, h,
                           arm->at("mean_cost").get<double>()});
    map.markers = {{"best mean", {best.at(x).get<double>()}, {best.at(y).get<double>()}, {"best-mean arm"}, "#d62728", true}};
    map.note = "mean cost over " + x + " and " + y + " with the other parameters at the best-mean arm";
    figure.panels.push_back(std::move(map));
  }
  return figure;
}

Result<Figure> ParallelFigure(const json& answer, const json& study) {
  if (!answer.contains("trials") || !answer.at("trials").is_array()) return Status::InvalidArgument("the answer holds no trials");
  const json& config = study.value("study", json::object()).value("config", json::object());
  if (!config.contains("space") || !config.at("space").is_array()) return Status::InvalidArgument("the study holds no space");
  std::vector<std::tuple<std::string, double, double>> axes;  // name, lower, upper
  for (const json& range : config.at("space"))
    axes.emplace_back(range.value("name", ""), range.value("lower", 0.0), range.value("upper", 1.0));
  double low = std::numeric_limits<double>::infinity(), high = -low;
  for (const json& trial : answer.at("trials"))
    if (trial.value("cost", json()).is_number()) {
      low = std::min(low, trial.at("cost").get<double>());
      high = std::max(high, trial.at("cost").get<double>());
    }
  Panel panel;
  panel.x_label = "parameter (each axis from its lower to its upper bound) and cost (lowest to highest)";
  panel.y_label = "position on the axis (0 = lower bound / lowest cost)";
  panel.y_min = -0.02;
  panel.y_max = 1.02;
  for (const auto& [name, lower, upper] : axes) panel.x_tick_labels.push_back(name);
  panel.x_tick_labels.push_back("cost");
  for (const json& trial : answer.at("trials")) {
    if (!trial.value("cost", json()).is_number()) continue;
    const double cost = trial.at("cost").get<double>();
    const double rank = high > low ? (cost - low) / (high - low) : 0.5;
    // Low cost (good) drawn dark, high cost light: the viridis colour of 1 - rank.
    Line line{"", {}, {}, ""};
    static constexpr const char* kShades[] = {"#fde725", "#b5de2b", "#6ece58", "#35b779", "#1f9e89",
                                              "#26828e", "#31688e", "#3e4989", "#482878", "#440154"};
    line.color = kShades[std::min<std::size_t>(9, static_cast<std::size_t>((1.0 - rank) * 10.0))];
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const auto& [name, lower, upper] = axes[i];
      const double value = trial.at("parameters").value(name, lower);
      line.x.push_back(static_cast<double>(i));
      line.y.push_back(upper > lower ? (value - lower) / (upper - lower) : 0.5);
    }
    line.x.push_back(static_cast<double>(axes.size()));
    line.y.push_back(rank);
    line.name = "trial " + trial.at("id").dump();
    panel.lines.push_back(std::move(line));
  }
  std::string ranges;
  for (const auto& [name, lower, upper] : axes) ranges += name + " [" + Number(lower) + ", " + Number(upper) + "]  ";
  panel.note = ranges + "cost [" + Number(low) + ", " + Number(high) + "]; dark lines are the cheapest trials";
  panel.legend = false;  // a line per trial: the colour says what a legend would
  Figure figure;
  figure.title = "Trials of study " + answer.value("study", std::string("?")) + " in parallel coordinates";
  figure.subtitle = std::to_string(panel.lines.size()) + " completed trials, coloured by cost (dark = low = better)";
  figure.panels.push_back(std::move(panel));
  figure.panel_height = 380;
  return figure;
}

}  // namespace gaitopt::plot
