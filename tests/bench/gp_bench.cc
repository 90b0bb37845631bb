// gp_bench: the cost of one UCL trial on the grid posterior, printed as JSON.
//
// A trial is "update and propose": condition the posterior on the trial just told, then pick the next arm
// as the UCL bandit does: the variance conditioned on the trials still pending, Q = mu + sigma
// * PhiInverse(1 - 1/(K t)) over every arm, and its argmax. Three ways of doing it are timed on the same
// grid and observations:
//   incremental  what the server's ucl optimiser does: GridPosterior::Observe (O(n·M)), VarianceGivenPending,
//                and CachePendingColumns for the arms in flight plus the new proposal, so that a trial
//                makes one pass over V (the proposal's covariance column) whatever the pending count
//   lazy         the same update deferred (GridPosterior::SetDeferredRows) and the argmax by branch and bound
//                (UclLeaders), which brings only the arms that can still win up to date; a pass over V
//                computes the deferred rows every kLazyDeferredRows trials
//   rebuild      GridPosterior::ObserveBatch of the one new trial, which recomputes L, V, mean and
//                variance from scratch (O(n^2·M)), then VarianceGivenPending
//   refit        the incremental update, then a MAP refit of the hyper-parameters (five starts, as ucl refits
//                after every result) and the rebuild under them: the path of ucl's default model (on the
//                server's model worker), with the fit's and the rebuild's times apart
//   predict      the textbook dense way: Predict over the whole grid for mean and variance, and again with
//                the pending arms added for the pending variance (O(n^2·M) twice)
// The anchor, in the same run: scikit-learn's GaussianProcessRegressor with the same kernel fixed, fitted on
// the same n observations and predicting mean and sd at every arm with one BLAS thread
// (gp_bench_sklearn.py, best of three), which is what a from-scratch posterior costs there; the ratios
// printed are its time over each method's time per trial.
// Each (configuration, method) runs in a child process of its own, so that its peak resident set
// (ru_maxrss from wait4) is its own; the posterior's own matrices are reported as posterior_bytes.
// The arm sequence is a fixed seeded one (the cost of a trial does not depend on which arm it is); the
// pending trials are the next few arms of that sequence. Eigen runs on one thread.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "server/gp/gp_regression.h"
#include "server/gp/grid_posterior.h"

namespace {

using gaitopt::Result;
using gaitopt::gp::GridPosterior;
using gaitopt::gp::MaternHyper;
using gaitopt::gp::Observation;
using nlohmann::json;

struct Config {
  int dims = 0;
  int arms = 0;
  int observations = 0;  // n after the last timed trial
};

struct Settings {
  int timed_trials = 32;    // incremental and lazy trials timed, ending at n (two of lazy's passes over V)
  int scratch_trials = 2;   // from-scratch trials timed, ending at n (each costs O(n^2·M))
  int pending = 2;          // trials still running at each proposal
  std::uint64_t seed = 1;
  std::vector<std::string> methods = {"incremental", "lazy", "rebuild", "refit", "predict"};
};

// Phi^-1(1 - 1/(K t)), K = sqrt(2 pi e), by bisection on erfc: the bench's own, so that it needs nothing
// from the server (a scalar per trial; its cost does not matter).
double UclQuantile(int t) {
  const double tail = 1.0 / (std::sqrt(2.0 * std::numbers::pi * std::numbers::e) * t);  // 1 - p
  double low = -10.0, high = 40.0;
  for (int i = 0; i < 200 && high - low > 1e-13; ++i) {
    const double mid = 0.5 * (low + high);
    (0.5 * std::erfc(mid / std::numbers::sqrt2) > tail ? low : high) = mid;
  }
  return 0.5 * (low + high);
}

// A regular grid when M is a d-th power (as a study's grid is), else seeded uniform points.
Eigen::MatrixXd MakeGrid(const Config& config, std::uint64_t seed) {
  const int per_axis = static_cast<int>(std::lround(std::pow(config.arms, 1.0 / config.dims)));
  Eigen::MatrixXd grid(config.arms, config.dims);
  if (std::pow(per_axis, config.dims) == config.arms && per_axis > 1) {
    for (int a = 0; a < config.arms; ++a) {
      int rest = a;
      for (int i = config.dims - 1; i >= 0; --i, rest /= per_axis) grid(a, i) = (rest % per_axis) / (per_axis - 1.0);
    }
    return grid;
  }
  std::mt19937_64 generator(seed);
  for (Eigen::Index i = 0; i < grid.size(); ++i) grid.data()[i] = static_cast<double>(generator() >> 11) * 0x1.0p-53;
  return grid;
}

// The trial sequence: seeded arms (one in five a repeat of an earlier one) and a smooth reward with noise.
std::vector<Observation> MakeTrials(const Eigen::MatrixXd& grid, int count, std::uint64_t seed) {
  std::mt19937_64 generator(seed);
  std::vector<Observation> trials;
  for (int t = 0; t < count; ++t) {
    const int arm = (t % 5 == 4) ? trials[static_cast<std::size_t>(t / 2)].arm
                                 : static_cast<int>(generator() % static_cast<std::uint64_t>(grid.rows()));
    double y = 0.1 * (static_cast<double>(generator() >> 11) * 0x1.0p-53 - 0.5);
    for (Eigen::Index i = 0; i < grid.cols(); ++i) y += std::sin(3.0 * grid(arm, i) + 0.7 * static_cast<double>(i));
    trials.push_back({arm, y, 1.0});
  }
  return trials;
}

// Rows of V the lazy method leaves deferred before a pass over V computes them all (GridPosterior::
// SetDeferredRows).
constexpr int kLazyDeferredRows = 16;

MaternHyper BenchHyper(int dims) {
  MaternHyper hyper;
  hyper.length_scales = Eigen::VectorXd::Constant(dims, 0.25);
  hyper.signal_variance = 1.0;
  hyper.noise_variance = 0.05;
  return hyper;
}

int ArgmaxUcl(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance, int t) {
  const double quantile = UclQuantile(t);
  Eigen::Index best = 0;
  (mean.array() + variance.array().max(0.0).sqrt() * quantile).maxCoeff(&best);
  return static_cast<int>(best);
}

std::vector<int> PendingAfter(const std::vector<Observation>& trials, int told, int pending) {
  std::vector<int> arms;
  for (int j = 0; j < pending; ++j) arms.push_back(trials[static_cast<std::size_t>(told + j)].arm);
  return arms;
}

using Clock = std::chrono::steady_clock;
double MillisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// A refit as the ucl optimiser makes one: MAP under the low-dimensional prior, from the current values and
// the prior's mode plus four seeded draws.
gaitopt::gp::FitOptions RefitOptions(const MaternHyper& current, int dims, std::uint64_t seed) {
  gaitopt::gp::FitOptions options;
  options.prior = gaitopt::gp::HyperPrior::LowDimensional(dims);
  options.bounds.noise_variance_min = 1e-4;
  options.starts_at = {current};
  options.random_starts = 4;
  options.seed = seed;
  return options;
}

double Mean(const std::vector<double>& values) {
  double sum = 0.0;
  for (double value : values) sum += value;
  return values.empty() ? 0.0 : sum / static_cast<double>(values.size());
}

// The timed trials of one method; returns the per-trial times in ms and sets *posterior_bytes. A refit
// trial also records the times of its two parts in (*parts)["fit"] and (*parts)["rebuild"].
std::vector<double> RunMethod(const std::string& method, const Config& config, const Settings& settings,
                              std::size_t* posterior_bytes, int* last_proposal,
                              std::map<std::string, std::vector<double>>* parts) {
  const Eigen::MatrixXd grid = MakeGrid(config, settings.seed);
  // One more than the pending ones: the arm the last timed proposal hands out.
  const std::vector<Observation> trials =
      MakeTrials(grid, config.observations + settings.pending + 1, settings.seed + 1);
  const MaternHyper hyper = BenchHyper(config.dims);
  const bool streaming = method == "incremental" || method == "lazy";
  const int timed = std::min(config.observations, streaming ? settings.timed_trials : settings.scratch_trials);
  std::vector<double>& fit_times = (*parts)["fit"];
  std::vector<double>& rebuild_times = (*parts)["rebuild"];
  const int first_timed = config.observations - timed;  // trials [first_timed, n) are timed
  std::vector<double> times;

  if (method == "predict") {
    *posterior_bytes = 0;
    for (int t = first_timed; t < config.observations; ++t) {
      const int n = t + 1;
      const std::vector<int> pending = PendingAfter(trials, n, settings.pending);
      const Clock::time_point start = Clock::now();
      Eigen::MatrixXd x(n + settings.pending, config.dims);
      Eigen::VectorXd residual(n + settings.pending);
      for (int i = 0; i < n + settings.pending; ++i) {
        const Observation& o = trials[static_cast<std::size_t>(i)];
        x.row(i) = grid.row(o.arm);
        residual(i) = o.y;  // zero prior mean; the pending values do not affect the variance
      }
      const Eigen::VectorXd ones = Eigen::VectorXd::Ones(n + settings.pending);
      const auto told = gaitopt::gp::Predict(x.topRows(n), residual.head(n), ones.head(n), hyper, grid);
      auto with_pending = told;
      if (settings.pending > 0) with_pending = gaitopt::gp::Predict(x, residual, ones, hyper, grid);
      if (!told.ok() || !with_pending.ok()) throw std::runtime_error("Predict failed: " + told.message());
      *last_proposal = ArgmaxUcl(told->mean, with_pending->variance, n);
      times.push_back(MillisecondsSince(start));
    }
    return times;
  }

  Result<GridPosterior> created = GridPosterior::Create(grid, hyper, Eigen::VectorXd::Zero(config.arms));
  if (!created.ok()) throw std::runtime_error(created.message());
  GridPosterior& posterior = *created;
  posterior.Reserve(config.observations + 8);  // as the UCL optimiser does, for its budget
  if (!posterior.ObserveBatch({trials.begin(), trials.begin() + first_timed}).ok()) {
    throw std::runtime_error("setup ObserveBatch failed");
  }
  const bool incremental = method == "incremental";
  const bool refit = method == "refit";
  const bool lazy = method == "lazy";
  if (lazy) posterior.SetDeferredRows(kLazyDeferredRows);
  // As the ucl optimiser does: the arms in flight (and the one being told) keep their covariance columns.
  if (incremental && !posterior.CachePendingColumns(PendingAfter(trials, first_timed, settings.pending + 1)).ok())
    throw std::runtime_error("setup CachePendingColumns failed");
  for (int t = first_timed; t < config.observations; ++t) {
    const Observation& o = trials[static_cast<std::size_t>(t)];
    const std::vector<int> pending = PendingAfter(trials, t + 1, settings.pending);
    const Clock::time_point start = Clock::now();
    if (lazy) {
      if (!posterior.Observe(o.arm, o.y, o.noise_multiplier).ok()) throw std::runtime_error("observe failed");
      const std::vector<bool> eligible(static_cast<std::size_t>(config.arms), true);  // as ArgmaxUcl
      Result<GridPosterior::Leaders> leaders = posterior.UclLeaders(UclQuantile(t + 1), pending, eligible, 1e-12);
      if (!leaders.ok()) throw std::runtime_error("UclLeaders failed: " + leaders.message());
      // As ArgmaxUcl: the largest value, the lowest arm among equal ones.
      const auto best = std::max_element(leaders->index.begin(), leaders->index.end());
      *last_proposal = leaders->arms[static_cast<std::size_t>(best - leaders->index.begin())];
      times.push_back(MillisecondsSince(start));
      (*parts)["evaluated"].push_back(leaders->evaluated);
      continue;
    }
    gaitopt::Status status =
        method == "incremental" || refit ? posterior.Observe(o.arm, o.y, o.noise_multiplier) : posterior.ObserveBatch({o});
    if (!status.ok()) throw std::runtime_error("observe failed: " + status.message());
    if (refit) {
      const Clock::time_point fit_start = Clock::now();
      Result<MaternHyper> fitted = gaitopt::gp::FitHyperparameters(
          posterior.ObservedInputs(), posterior.ObservedResiduals(), posterior.ObservedNoiseMultipliers(),
          RefitOptions(posterior.hyper(), config.dims, settings.seed + static_cast<std::uint64_t>(t)));
      if (!fitted.ok()) throw std::runtime_error("refit failed: " + fitted.message());
      fit_times.push_back(MillisecondsSince(fit_start));
      const Clock::time_point rebuild_start = Clock::now();
      status = posterior.Rebuild(*fitted);
      if (!status.ok()) throw std::runtime_error("rebuild failed: " + status.message());
      rebuild_times.push_back(MillisecondsSince(rebuild_start));
    }
    Result<Eigen::VectorXd> variance = posterior.VarianceGivenPending(pending);
    if (!variance.ok()) throw std::runtime_error("VarianceGivenPending failed: " + variance.message());
    *last_proposal = ArgmaxUcl(posterior.mean(), *variance, t + 1);
    // The proposal (in this fixed sequence, the next arm after the pending ones) joins the arms in
    // flight: its column is the one pass over V of this trial.
    if (incremental && !posterior.CachePendingColumns(PendingAfter(trials, t + 1, settings.pending + 1)).ok())
      throw std::runtime_error("CachePendingColumns failed");
    times.push_back(MillisecondsSince(start));
  }
  *posterior_bytes = posterior.MemoryBytes();
  return times;
}

// Runs one method in a child process; the child writes its JSON to a pipe, the parent adds ru_maxrss.
json RunInChild(const std::string& method, const Config& config, const Settings& settings) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    close(fds[0]);
    json result;
    try {
      std::size_t bytes = 0;
      int proposal = -1;
      std::map<std::string, std::vector<double>> parts;
      const std::vector<double> times = RunMethod(method, config, settings, &bytes, &proposal, &parts);
      result = {{"trials_timed", times.size()},
                {"ms_per_trial_mean", Mean(times)},
                {"ms_per_trial_min", *std::min_element(times.begin(), times.end())},
                {"ms_per_trial_max", *std::max_element(times.begin(), times.end())},
                {"posterior_bytes", bytes},
                {"last_proposal", proposal}};
      for (const auto& [part, part_times] : parts)
        if (!part_times.empty()) result[(part == "evaluated" ? "arms_" : "ms_") + part + "_mean"] = Mean(part_times);
    } catch (const std::exception& error) {
      result = {{"error", error.what()}};
    }
    const std::string text = result.dump();
    ssize_t written = 0;
    while (written < static_cast<ssize_t>(text.size())) {
      const ssize_t w = write(fds[1], text.data() + written, text.size() - static_cast<std::size_t>(written));
      if (w <= 0) break;
      written += w;
    }
    close(fds[1]);
    _exit(0);
  }
  close(fds[1]);
  std::string text;
  char buffer[4096];
  for (ssize_t r; (r = read(fds[0], buffer, sizeof buffer)) > 0;) text.append(buffer, static_cast<std::size_t>(r));
  close(fds[0]);
  int status = 0;
  struct rusage usage {};
  wait4(pid, &status, 0, &usage);
  json result = json::parse(text, nullptr, false);
  if (result.is_discarded()) result = {{"error", "child exited without a result (status " + std::to_string(status) + ")"}};
  result["peak_rss_bytes"] = static_cast<std::int64_t>(usage.ru_maxrss) * 1024;  // Linux: KiB
  return result;
}

// Writes the configuration's grid and first n observations where gp_bench_sklearn.py reads them, runs it,
// and returns its JSON (or {"error": ...}).
json SklearnAnchor(const Config& config, const Settings& settings, const std::string& script) {
  const Eigen::MatrixXd grid = MakeGrid(config, settings.seed);
  const std::vector<Observation> trials = MakeTrials(grid, config.observations, settings.seed + 1);
  const MaternHyper hyper = BenchHyper(config.dims);
  const std::string prefix = "/tmp/gp_bench_sklearn." + std::to_string(getpid());
  {
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows = grid;
    std::ofstream(prefix + ".grid", std::ios::binary)
        .write(reinterpret_cast<const char*>(rows.data()), static_cast<std::streamsize>(rows.size() * sizeof(double)));
    std::ofstream observed(prefix + ".obs", std::ios::binary);
    for (const Observation& o : trials) {
      for (Eigen::Index i = 0; i < grid.cols(); ++i) observed.write(reinterpret_cast<const char*>(&grid(o.arm, i)), sizeof(double));
      observed.write(reinterpret_cast<const char*>(&o.y), sizeof(double));
    }
    std::vector<double> scales(hyper.length_scales.data(), hyper.length_scales.data() + hyper.length_scales.size());
    std::ofstream(prefix + ".json") << json{{"d", config.dims}, {"M", config.arms}, {"n", config.observations},
                                            {"length_scales", scales}, {"signal_variance", hyper.signal_variance},
                                            {"noise_variance", hyper.noise_variance}}.dump();
  }
  std::string text;
  if (FILE* pipe = ::popen(("/usr/bin/python3 " + script + " " + prefix).c_str(), "r")) {
    char buffer[4096];
    for (std::size_t r; (r = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) text.append(buffer, r);
    ::pclose(pipe);
  }
  for (const char* suffix : {".grid", ".obs", ".json"}) std::remove((prefix + suffix).c_str());
  json result = json::parse(text, nullptr, false);
  if (result.is_discarded() || !result.contains("fit_predict_s")) return {{"error", "gp_bench_sklearn.py gave no result"}};
  return result;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gp_bench: time per UCL trial (update and propose) and peak memory of the grid posterior, "
               "incremental against from-scratch, printed as JSON on stdout"};
  Settings settings;
  bool quick = false;
  app.add_option("--timed-trials", settings.timed_trials, "incremental trials timed per configuration, ending at n")
      ->check(CLI::PositiveNumber);
  app.add_option("--scratch-trials", settings.scratch_trials,
                 "from-scratch trials timed per configuration (each O(n^2 M))")
      ->check(CLI::PositiveNumber);
  app.add_option("--pending", settings.pending, "trials still running at each proposal")->check(CLI::NonNegativeNumber);
  app.add_option("--seed", settings.seed, "seed of the grid and the trial sequence");
  app.add_option("--methods", settings.methods, "subset of: incremental lazy rebuild refit predict")
      ->check(CLI::IsMember({"incremental", "lazy", "rebuild", "refit", "predict"}));
  std::string sklearn_script = GAITOPT_GP_BENCH_SKLEARN;
  bool no_sklearn = false;
  app.add_option("--sklearn-script", sklearn_script, "the scikit-learn anchor script")->check(CLI::ExistingFile);
  app.add_flag("--no-sklearn", no_sklearn, "skip the scikit-learn anchor");
  app.add_flag("--quick", quick, "small configurations only (a smoke run of a few seconds)");
  std::vector<std::string> only;
  app.add_option("--config", only, "run only these configurations, each d,M,n (e.g. 5,100000,100)");
  CLI11_PARSE(app, argc, argv);

  Eigen::setNbThreads(1);
  std::vector<Config> configs = {{3, 8000, 20}, {3, 8000, 100}, {5, 100000, 100}, {5, 100000, 500}};
  if (quick) configs = {{3, 1000, 20}, {5, 3125, 50}};
  if (!only.empty()) {
    configs.clear();
    for (const std::string& text : only) {
      Config config;
      if (std::sscanf(text.c_str(), "%d,%d,%d", &config.dims, &config.arms, &config.observations) != 3 ||
          config.dims < 1 || config.arms < 1 || config.observations < 1) {
        std::cerr << "gp_bench: --config wants d,M,n with each at least 1, got '" << text << "'\n";
        return 2;
      }
      configs.push_back(config);
    }
  }

  struct rusage self {};
  getrusage(RUSAGE_SELF, &self);
  json report = {{"benchmark", "gp_bench"},
                 {"eigen_threads", Eigen::nbThreads()},
                 {"pending_arms", settings.pending},
                 {"parent_rss_bytes_at_fork", static_cast<std::int64_t>(self.ru_maxrss) * 1024},
                 {"configurations", json::array()}};
  for (const Config& config : configs) {
    json entry = {{"d", config.dims}, {"M", config.arms}, {"n", config.observations}};
    for (const std::string& method : settings.methods) {
      entry[method] = RunInChild(method, config, settings);
      std::cerr << "d=" << config.dims << " M=" << config.arms << " n=" << config.observations << " " << method
                << ": " << entry[method].dump() << "\n";
    }
    if (entry.contains("incremental") && entry.contains("rebuild") &&
        entry["incremental"].contains("ms_per_trial_mean") && entry["rebuild"].contains("ms_per_trial_mean")) {
      entry["speedup_over_rebuild"] = entry["rebuild"]["ms_per_trial_mean"].get<double>() /
                                      entry["incremental"]["ms_per_trial_mean"].get<double>();
    }
    if (!no_sklearn) {
      entry["sklearn"] = SklearnAnchor(config, settings, sklearn_script);
      std::cerr << "d=" << config.dims << " M=" << config.arms << " n=" << config.observations
                << " sklearn: " << entry["sklearn"].dump() << "\n";
      if (entry["sklearn"].contains("fit_predict_s")) {
        const double sklearn_ms = 1e3 * entry["sklearn"]["fit_predict_s"].get<double>();
        for (const std::string& method : settings.methods)
          if (entry[method].contains("ms_per_trial_mean"))
            entry[method]["sklearn_over_this"] = sklearn_ms / entry[method]["ms_per_trial_mean"].get<double>();
      }
    }
    // Every method with fixed hyper-parameters saw the same data, so each must propose the same arm after
    // the last trial (a refit changes them, and so may its proposal).
    std::vector<int> proposals;
    std::size_t fixed_methods = 0;
    for (const std::string& method : settings.methods) {
      if (method == "refit") continue;
      ++fixed_methods;
      if (entry[method].contains("last_proposal")) proposals.push_back(entry[method]["last_proposal"].get<int>());
    }
    entry["proposals_agree"] = proposals.size() == fixed_methods &&
                               std::adjacent_find(proposals.begin(), proposals.end(), std::not_equal_to<>()) ==
                                   proposals.end();
    report["configurations"].push_back(entry);
  }
  // The targets at d = 5, M = 100 000, n = 100: a UCL step (update and propose) in at most 2 ms and
  // 300 times faster than scikit-learn's from-scratch posterior, a from-scratch rebuild in at most 100 ms.
  for (const json& entry : report["configurations"]) {
    if (entry["d"] != 5 || entry["M"] != 100000 || entry["n"] != 100) continue;
    json target = {{"d", 5}, {"M", 100000}, {"n", 100}};
    const std::string step = entry.contains("lazy") ? "lazy" : "incremental";  // the server's UCL step
    if (entry.contains(step) && entry[step].contains("ms_per_trial_mean")) {
      const double ms = entry[step]["ms_per_trial_mean"].get<double>();
      target["step_method"] = step;
      target["step_ms"] = ms;
      target["step_ms_limit"] = 2.0;
      target["step_met"] = ms <= 2.0;
      if (entry[step].contains("sklearn_over_this")) {
        target["step_sklearn_ratio"] = entry[step]["sklearn_over_this"];
        target["step_sklearn_ratio_met"] = entry[step]["sklearn_over_this"].get<double>() >= 300.0;
      }
    }
    if (entry.contains("refit") && entry["refit"].contains("ms_rebuild_mean")) {
      const double ms = entry["refit"]["ms_rebuild_mean"].get<double>();
      target["rebuild_ms"] = ms;
      target["rebuild_ms_limit"] = 100.0;
      target["rebuild_met"] = ms <= 100.0;
    }
    report["target"] = target;
  }
  std::cout << report.dump(1) << "\n";
  return 0;
}
