// compare: the paper's comparison (§VI, Table II and Fig. 4) on our simulated QRHex, in-process without
// DDS, made a paired comparison with a reference no method ran (docs/RESULTS.md, "compare: the set-up").
// The optimisers run through the same ask/tell interface (MakeOptimizer) the server uses.
//
//  1. Prior: every arm of the study's grid once on the uncalibrated crude model (the compiled defaults,
//     deploy/models/qrhex.json, or --crude-model), deterministic, as a simulation prior study would be.
//  2. The "physical" robot: a model whose parameters differ from the crude one's (DefaultPhysical in compare_options.h,
//     or --physical-model, e.g. deploy/models/qrhex-heavy.json) run in reality-gap mode
//     (sim-agent/reality_gap.h, options --gap-*), so every trial draws a battery shift, friction,
//     start-angle jitter and motion-capture noise, and the motors heat up over a session of trials.
//  3. Reference C* (tests/bench/reference.h): the physical robot's best grid-arm mean. Every arm is
//     screened with --reference-screen trials, the --reference-best lowest are re-measured with
//     --reference-trials fresh trials each, and C* is the lowest re-measured mean, with its standard
//     error. The trials run in sessions of --trials on fresh robots of their own seed streams, so they
//     see an epoch's conditions but are none of its trials. It depends on the model, the study, --seed,
//     the --gap-* options and the counts, never on the methods or their settings; --reference-cache
//     FILE keeps it between runs.
//  4. Epochs: for each method and epoch e, a fresh robot (reality-gap seed derived from --seed and e, the
//     same for every method: common random numbers, so epochs pair) runs --trials completed trials
//     proposed by the method, built for that epoch by MakeOptimizer with its own seed (derived from
//     --seed, the method's name and e: independent across methods and epochs; for ucl this refits its
//     prior every epoch). `ucl` gets the prior, `nelder-mead` starts from the prior's best d+1 gaits,
//     `annealing` from the prior's best gait. A method that stops proposing (a converged simplex, a
//     cooled schedule) runs its final gait for the rest of the epoch.
//  5. Per epoch: cumulative regret sum_t (C(theta_t) - C*) (query/regret.h, "given" reference) at trial
//     min(10, --trials) and --trials; the convergence trial, the first trial of the first run of
//     --converge-run proposals of the same gait (coordinates within 1e-9), and whether it is at or
//     before --converge-by; specific resistance at the start gait (the prior's best) and at the end gait
//     (NM: the best vertex; annealing: theta_old, what Algorithm 1 returns; ucl: the arm of the largest
//     posterior mean reward, as `gaitopt best` reports; others: the gait run most often, ties to the
//     lower mean cost), each the mean of --validation-trials trials on one fresh robot per epoch for
//     both, so the % change is paired.
//  6. Per pair of methods: wins (lower cumulative regret at --trials in the same epoch) and the
//     two-sided Wilcoxon signed-rank p-value of the per-epoch differences (tests/bench/paired_stats.h:
//     exact without zeros or ties, else the normal approximation with tie correction).
//
// Prints a Markdown table on stdout (mean ± sd over epochs; wins "w/n (p)" of the row's method against
// each column's; the fraction of epochs converged by --converge-by and the median convergence trial of
// those that converged; SR change as median and mean ± sd) and progress on stderr; writes an SVG of
// cumulative regret against trial (--svg) and every number, every trial and the reference with how it
// was estimated as JSON (--json). Deterministic: the same command gives the same numbers, whatever
// --jobs is. Run with --help.
#include <CLI/CLI.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/optimizer.h"
#include "query/regret.h"
#include "gait/json_text.h"
#include "study/study.h"
#include "server/nelder_mead.h"  // RankPriorGaits: the start gait
#include "sim-agent/model_file.h"
#include "tests/bench/bench_trials.h"
#include "tests/bench/compare_options.h"
#include "tests/bench/compare_report.h"
#include "tests/bench/reference.h"
#include "tests/bench/regret_svg.h"

namespace {

using gaitopt::Result;
using gaitopt::Status;
using gaitopt::bench::Epoch;
using gaitopt::bench::Settings;
using gaitopt::bench::Trial;
using gaitopt::Point;
using gaitopt::StudyConfig;
using gaitopt::sim::ModelParams;
using Json = nlohmann::ordered_json;

// The paper's bound gait space (duty, sweep, offset at 3.4 Hz) as a study file; the algorithm is set
// per method.
constexpr const char* kDefaultStudy = R"({
  "name": "compare", "budget": 20,
  "space": [
    {"name": "duty",       "lower": 0.2,  "upper": 0.8, "steps": 13},
    {"name": "sweep_rad",  "lower": 0.3,  "upper": 2.5, "steps": 12},
    {"name": "offset_rad", "lower": -1.0, "upper": 1.0, "steps": 11}
  ],
  "gait":  {"frequency_hz": 3.4, "leg_phase_rad": [0, 0, 3.14159265, 3.14159265]},
  "trial": {"duration_s": 30, "sample_rate_hz": 100, "settle_s": 2},
  "cost":  {"alpha": 0.5, "harmonics": 10, "window_hz": 1.0}
})";

int Fail(const std::string& message) {
  std::cerr << "compare: " << message << "\n";
  return 1;
}

Result<StudyConfig> MethodConfig(const Json& base, const std::string& method, std::uint64_t seed,
                                 const Settings& settings) {
  Json study = base;
  Json algorithm = {{"name", method}, {"seed", seed}};
  for (const std::string& extra : settings.algorithm_settings) {
    if (extra.rfind(method + "=", 0) != 0) continue;
    const Json merged = Json::parse(extra.substr(method.size() + 1), nullptr, false);
    if (merged.is_discarded() || !merged.is_object()) return Status::InvalidArgument("--settings " + extra + ": not a JSON object");
    for (const auto& [key, value] : merged.items()) algorithm[key] = value;
  }
  study["algorithm"] = algorithm;
  study["budget"] = settings.trials;
  study["prior"] = {{"study", "crude-model-grid"}};
  return gaitopt::ParseStudy(study.dump());
}

// The study file without its algorithm and prior (set per method).
Result<Json> LoadStudyBase(const std::string& path) {
  std::string text = kDefaultStudy;
  if (!path.empty()) {
    Result<std::string> contents = gaitopt::ReadTextFile(path, "study file", gaitopt::kMaxJsonBytes);
    if (!contents.ok()) return contents.status();
    text = *contents;
  }
  Json base = Json::parse(text, nullptr, false);
  if (base.is_discarded() || !base.is_object()) return Status::InvalidArgument("study file: not a JSON object");
  base.erase("algorithm");
  base.erase("prior");
  return base;
}

Result<ModelParams> LoadModel(const std::string& path, const ModelParams& fallback) {
  if (path.empty()) return fallback;
  return gaitopt::sim::LoadModelFile(path);
}

// The gait an epoch ended on (see the header comment).
Point EndGait(const gaitopt::server::Optimizer& optimizer) { return optimizer.Recommendation().value_or(Point{}); }

void RunEpoch(const StudyConfig& config, gaitopt::server::Optimizer& optimizer, const ModelParams& physical,
              const Settings& settings, Epoch* epoch) {
  gaitopt::sim::RealityGapOptions options = settings.gap;
  options.seed = gaitopt::bench::DeriveSeed(settings.seed, gaitopt::bench::kEpochRobot, static_cast<std::uint64_t>(epoch->index));
  gaitopt::sim::RealityGap robot(options);
  int completed = 0;
  while (completed < settings.trials && epoch->failures <= settings.trials) {
    std::optional<Point> point = epoch->stopped_early ? std::nullopt : optimizer.Ask();
    if (!point) {
      epoch->stopped_early = true;
      point = EndGait(optimizer);
      if (point->empty()) break;
    }
    const bool imu = settings.height_source == "imu";
    const std::uint64_t imu_seed =
        gaitopt::bench::DeriveSeed(options.seed, gaitopt::bench::kImuNoise, static_cast<std::uint64_t>(epoch->log.size()));
    Trial trial = gaitopt::bench::RunTrial(config, *point, physical, &robot, imu ? &settings.imu : nullptr, imu_seed);
    if (!epoch->stopped_early) {
      if (trial.told_cost()) optimizer.Tell(*point, *trial.told_cost());
      if (!trial.told_cost()) optimizer.TellFailed(*point);
    }
    completed += trial.cost ? 1 : 0;
    epoch->failures += trial.cost ? 0 : 1;
    epoch->log.push_back(std::move(trial));
  }
  if (completed < settings.trials) epoch->error = "too many failed trials";
  epoch->end_gait = EndGait(optimizer);
}

// Builds the epoch's optimiser with its own seed (for ucl: fitting the prior) and runs the epoch.
void BuildAndRunEpoch(const StudyConfig& method_config, const gaitopt::server::PriorData& prior,
                      const ModelParams& physical, const Settings& settings, Epoch* epoch) {
  StudyConfig config = method_config;
  epoch->optimizer_seed = gaitopt::bench::OptimizerSeed(settings.seed, epoch->method, epoch->index);
  config.seed = epoch->optimizer_seed;
  const auto started = std::chrono::steady_clock::now();
  Result<std::unique_ptr<gaitopt::server::Optimizer>> made = gaitopt::server::MakeOptimizer(config, prior);
  epoch->build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (!made.ok()) {
    epoch->error = made.message();
    return;
  }
  if (auto snapshot = (*made)->Snapshot()) epoch->hyperparameters_json = snapshot->hyperparameters_json;
  RunEpoch(config, **made, physical, settings, epoch);
  if (auto snapshot = (*made)->Snapshot()) epoch->end_hyperparameters_json = snapshot->hyperparameters_json;
}

// The prior: every arm of the grid once on the crude model. Sets *arms (the grid in the grid
// optimiser's order) and *prior (the successful trials).
Status RunPrior(const StudyConfig& grid_config, const ModelParams& crude, int jobs, std::vector<Point>* arms,
                gaitopt::server::PriorData* prior) {
  Result<std::unique_ptr<gaitopt::server::Optimizer>> grid = gaitopt::server::MakeOptimizer(grid_config);
  if (!grid.ok()) return grid.status();
  while (std::optional<Point> point = (*grid)->Ask()) arms->push_back(*point);
  std::vector<Trial> trials(arms->size());
  gaitopt::bench::ParallelFor(static_cast<int>(arms->size()), jobs, "prior on the crude model", [&](int i) {
    trials[static_cast<std::size_t>(i)] = gaitopt::bench::RunTrial(grid_config, (*arms)[static_cast<std::size_t>(i)], crude, nullptr);
  });
  for (const Trial& trial : trials)
    if (trial.cost) prior->push_back({trial.point, *trial.cost});
  if (prior->empty()) return Status::InvalidArgument("every prior trial failed");
  return Status::Ok();
}

// The reference from the cache when it holds one for these inputs, else estimated (and cached).
Result<gaitopt::bench::Reference> GetReference(const StudyConfig& grid_config, const std::vector<Point>& arms,
                                               const ModelParams& physical, const Settings& settings, bool* cached) {
  gaitopt::bench::ReferenceOptions options = settings.reference;
  options.seed = settings.seed;
  options.gap = settings.gap;
  options.session_trials = settings.trials;
  options.jobs = settings.jobs;
  const Json key = gaitopt::bench::ReferenceKey(grid_config, physical, options);
  *cached = false;
  if (!settings.reference_cache.empty()) {
    Result<gaitopt::bench::Reference> found = gaitopt::bench::LoadCachedReference(settings.reference_cache, key);
    if (found.ok()) {
      *cached = true;
      return found;
    }
    std::cerr << "compare: " << found.message() << "; estimating it\n";
  }
  Result<gaitopt::bench::Reference> estimated = gaitopt::bench::EstimateReference(grid_config, arms, physical, options);
  if (!estimated.ok() || settings.reference_cache.empty()) return estimated;
  if (Status stored = gaitopt::bench::StoreCachedReference(settings.reference_cache, key, *estimated); !stored.ok())
    return stored;
  return estimated;
}

// `validation_trials` trials of one gait on epoch `epoch`'s validation robot: every method's start and
// end gait of an epoch, and the reference's, are measured on the same robot (paired).
std::vector<Trial> ValidationSession(const StudyConfig& config, const Point& gait, int epoch, const ModelParams& physical,
                                     const Settings& settings) {
  using gaitopt::bench::DeriveSeed;
  return gaitopt::bench::RunSession(config, std::vector<Point>(static_cast<std::size_t>(settings.validation_trials), gait),
                                    physical, settings.gap,
                                    DeriveSeed(settings.seed, gaitopt::bench::kValidationRobot, static_cast<std::uint64_t>(epoch)));
}

// Start and end specific resistance, paired per epoch, and the specific resistance at the reference's gait
// (what handing over the best arm would give) per epoch in *at_reference.
void ValidateEpochs(const StudyConfig& config, const Point& start_gait, const Point& reference_gait,
                    const ModelParams& physical, const Settings& settings, std::vector<Epoch>* epochs,
                    std::vector<std::vector<Trial>>* at_reference) {
  std::vector<std::vector<Trial>> start(static_cast<std::size_t>(settings.epochs));
  at_reference->assign(static_cast<std::size_t>(settings.epochs), {});
  std::vector<std::function<void()>> tasks;
  const auto session = [&](const Point& gait, int epoch) { return ValidationSession(config, gait, epoch, physical, settings); };
  for (int e = 0; e < settings.epochs; ++e) {
    tasks.push_back([&, e] { start[static_cast<std::size_t>(e)] = session(start_gait, e); });
    tasks.push_back([&, e] { (*at_reference)[static_cast<std::size_t>(e)] = session(reference_gait, e); });
  }
  for (Epoch& epoch : *epochs)
    tasks.push_back([&, target = &epoch] { target->end_validation = session(target->end_gait, target->index); });
  gaitopt::bench::ParallelFor(static_cast<int>(tasks.size()), settings.jobs, "specific resistance",
                              [&](int i) { tasks[static_cast<std::size_t>(i)](); });
  for (Epoch& epoch : *epochs) epoch.start_validation = start[static_cast<std::size_t>(epoch.index)];
}

// Sets each epoch's cumulative regret against the reference cost.
Status SetRegret(double reference_cost, std::vector<Epoch>* epochs) {
  gaitopt::query::RegretOptions against;
  against.reference_cost = reference_cost;
  for (Epoch& epoch : *epochs) {
    std::vector<gaitopt::query::RegretTrial> trials;
    for (std::size_t i = 0; i < epoch.log.size(); ++i)
      trials.push_back({static_cast<std::int64_t>(i + 1), epoch.log[i].point, epoch.log[i].cost});
    Result<gaitopt::query::RegretReport> regret = gaitopt::query::ComputeRegret(trials, against);
    if (!regret.ok()) return regret.status();
    for (const gaitopt::query::RegretStep& step : regret->steps) epoch.cumulative.push_back(step.cumulative);
  }
  return Status::Ok();
}

// The JSON document: the command, the settings, the models, the reference with how it was estimated, and
// per method its figures, paired comparisons and every epoch's trials.
Json OutputJson(int argc, char** argv, const Settings& settings, const StudyConfig& grid_config, const ModelParams& crude,
                const ModelParams& physical, const Point& start_gait, const gaitopt::bench::Reference& reference,
                bool cached, std::size_t arms, std::size_t prior_failed) {
  std::string command = argv[0];
  for (int i = 1; i < argc; ++i) command += std::string(" '") + argv[i] + "'";
  Json reference_json = gaitopt::bench::ReferenceToJson(reference);
  reference_json["gait"] = gaitopt::bench::PointJson(grid_config, reference.gait);
  reference_json["from_cache"] = cached;
  reference_json["how"] =
      "the lowest mean of the " + std::to_string(settings.reference.best) + " grid arms with the lowest screening means (" +
      std::to_string(settings.reference.screen_trials) + " trials on each of the " + std::to_string(arms) +
      " arms), each re-measured with " + std::to_string(settings.reference.remeasure_trials) +
      " fresh trials; only the re-measurement counts; se = sd / sqrt(trials); all trials shuffled into sessions of " +
      std::to_string(settings.trials) + " on fresh robots of the reference's own seed streams";
  return {{"command", command},
          {"settings",
           {{"epochs", settings.epochs},
            {"methods", settings.methods},
            {"algorithm_settings", settings.algorithm_settings},
            {"trials", settings.trials},
            {"seed", settings.seed},
            {"validation_trials", settings.validation_trials},
            {"converge_run", settings.convergence.run},
            {"converge_by", settings.convergence.by_trial},
            {"reference_screen", settings.reference.screen_trials},
            {"reference_best", settings.reference.best},
            {"reference_trials", settings.reference.remeasure_trials},
            {"reality_gap", gaitopt::bench::RealityGapJson(settings.gap)},
            {"height_source", settings.height_source},
            {"imu", {{"rate_hz", settings.imu.rate_hz}, {"accel_noise_density", settings.imu.noise.accel_noise_density},
                     {"accel_bias_sd", settings.imu.noise.accel_bias_sd}, {"accel_bias_walk", settings.imu.noise.accel_bias_walk},
                     {"attitude_offset_sd_rad", settings.imu.noise.attitude_offset_sd_rad},
                     {"attitude_noise_sd_rad", settings.imu.noise.attitude_noise_sd_rad},
                     {"position_m", {settings.imu.mount.x_m, settings.imu.mount.z_m}},
                     {"lever_arm", settings.imu.lever_arm}}},
            {"prior_arms", arms},
            {"prior_failed", prior_failed},
            {"crude_model", Json::parse(gaitopt::sim::ModelToJson(crude))},
            {"physical_model", Json::parse(gaitopt::sim::ModelToJson(physical))},
            {"physical_model_file", settings.physical_model_file}}},
          {"start_gait", gaitopt::bench::PointJson(grid_config, start_gait)},
          {"reference", reference_json},
          {"methods", Json::object()}};
}

// What the comparison is run on: the study per method and the two models.
struct Inputs {
  StudyConfig grid_config;
  std::map<std::string, StudyConfig> configs;  // per method
  ModelParams crude, physical;
};

Result<Inputs> LoadInputs(const Settings& settings) {
  Result<Json> base = LoadStudyBase(settings.study_file);
  if (!base.ok()) return base.status();
  Result<ModelParams> crude = LoadModel(settings.crude_model_file, ModelParams{});
  if (!crude.ok()) return crude.status();
  Result<ModelParams> physical = LoadModel(settings.physical_model_file, gaitopt::bench::DefaultPhysical(*crude));
  if (!physical.ok()) return physical.status();
  if (std::string why; !physical->Valid(&why)) return Status::InvalidArgument("physical model: " + why);
  Result<StudyConfig> grid_config = MethodConfig(*base, "grid", settings.seed, settings);
  if (!grid_config.ok()) return Status::InvalidArgument("study: " + grid_config.message());
  Inputs inputs{*grid_config, {}, *crude, *physical};
  for (const std::string& method : settings.methods) {
    Result<StudyConfig> config = MethodConfig(*base, method, settings.seed, settings);
    if (!config.ok()) return Status::InvalidArgument(method + ": " + config.message());
    inputs.configs.emplace(method, *config);
  }
  return inputs;
}

// What the comparison found.
struct Outcome {
  std::vector<Point> arms;
  gaitopt::server::PriorData prior;
  Point start_gait;
  gaitopt::bench::Reference reference;
  bool reference_cached = false;
  std::vector<Epoch> epochs;
  std::vector<std::vector<Trial>> at_reference;  // per epoch: validation trials at the reference's gait
};

// Steps 1 and 3-5 of the header comment.
Status RunComparison(const Settings& settings, const Inputs& inputs, Outcome* outcome) {
  if (Status ran = RunPrior(inputs.grid_config, inputs.crude, settings.jobs, &outcome->arms, &outcome->prior); !ran.ok())
    return ran;
  outcome->start_gait = gaitopt::server::RankPriorGaits(outcome->prior, inputs.grid_config.space).front().point;
  Result<gaitopt::bench::Reference> reference =
      GetReference(inputs.grid_config, outcome->arms, inputs.physical, settings, &outcome->reference_cached);
  if (!reference.ok()) return reference.status();
  outcome->reference = *reference;
  std::vector<Epoch>& epochs = outcome->epochs;
  for (const std::string& method : settings.methods)
    for (int e = 0; e < settings.epochs; ++e) {
      epochs.emplace_back();
      epochs.back().method = method;
      epochs.back().index = e;
    }
  gaitopt::bench::ParallelFor(static_cast<int>(epochs.size()), settings.jobs, "epochs", [&](int i) {
    Epoch& epoch = epochs[static_cast<std::size_t>(i)];
    BuildAndRunEpoch(inputs.configs.at(epoch.method), outcome->prior, inputs.physical, settings, &epoch);
  });
  for (const Epoch& epoch : epochs)
    if (!epoch.error.empty())
      return Status::InvalidArgument(epoch.method + " epoch " + std::to_string(epoch.index) + ": " + epoch.error);
  ValidateEpochs(inputs.grid_config, outcome->start_gait, outcome->reference.gait, inputs.physical, settings, &epochs,
                 &outcome->at_reference);
  if (Status set = SetRegret(outcome->reference.cost, &epochs); !set.ok()) return set;
  gaitopt::bench::SetConvergence(settings.convergence, &epochs);
  return Status::Ok();
}

// Step 6 and the output: the table and the reference on stdout, the SVG, the JSON.
Status Report(int argc, char** argv, const Settings& settings, const Inputs& inputs, const Outcome& outcome,
              double seconds) {
  std::vector<gaitopt::bench::MethodSummary> summaries;
  std::vector<gaitopt::bench::PairedComparison> pairs;
  for (const std::string& method : settings.methods) {
    summaries.push_back(gaitopt::bench::Summarise(outcome.epochs, method, settings.trials, settings.convergence));
    for (const std::string& other : settings.methods)
      if (other != method) pairs.push_back(gaitopt::bench::ComparePaired(outcome.epochs, method, other, settings.trials));
  }
  Json out = OutputJson(argc, argv, settings, inputs.grid_config, inputs.crude, inputs.physical, outcome.start_gait,
                        outcome.reference, outcome.reference_cached, outcome.arms.size(),
                        outcome.arms.size() - outcome.prior.size());
  std::vector<gaitopt::bench::Curve> curves;
  for (const gaitopt::bench::MethodSummary& summary : summaries) {
    Json method = gaitopt::bench::MethodJson(inputs.grid_config, summary, pairs, outcome.epochs, settings.trials);
    curves.push_back({summary.method, method["cumulative_regret_mean"].get<std::vector<double>>(),
                      method["cumulative_regret_sd"].get<std::vector<double>>()});
    out["methods"][summary.method] = std::move(method);
  }
  const gaitopt::bench::ReferenceSr at_reference = gaitopt::bench::SummariseReferenceSr(outcome.epochs, outcome.at_reference);
  out["reference"]["specific_resistance"] = gaitopt::bench::ReferenceSrJson(at_reference);
  out["seconds"] = seconds;
  std::cout << gaitopt::bench::MarkdownTable(summaries, pairs, settings.trials, settings.convergence);
  std::cout << gaitopt::bench::ReferenceSrLine(at_reference, settings.validation_trials);
  const gaitopt::bench::Reference& reference = outcome.reference;
  std::printf("\nreference C* = %.3f ± %.3f (se; mean of %d fresh trials at %s, the best of %zu re-measured grid arms%s); "
              "start gait (prior's best) %s; %zu prior arms, %zu failed; %.0f s\n",
              reference.cost, reference.se, reference.trials,
              gaitopt::bench::PointJson(inputs.grid_config, reference.gait).dump().c_str(), reference.candidates.size(),
              outcome.reference_cached ? ", from the cache" : "",
              gaitopt::bench::PointJson(inputs.grid_config, outcome.start_gait).dump().c_str(), outcome.arms.size(),
              outcome.arms.size() - outcome.prior.size(), seconds);
  std::ofstream svg(settings.svg_path);
  // The title names the robot and the seed: each run's figure says which it is.
  const std::string robot = settings.physical_model_file.empty()
                                ? std::string("the default robot")
                                : std::filesystem::path(settings.physical_model_file).stem().string();
  svg << gaitopt::bench::RegretSvg(
      curves, settings.trials, "Cumulative regret on " + robot + ", seed " + std::to_string(settings.seed),
      "mean of " + std::to_string(settings.epochs) + " paired epochs per method, +-1 sd band (lower is better)");
  if (!svg) return Status::InvalidArgument("cannot write " + settings.svg_path);
  if (settings.json_path.empty()) return Status::Ok();
  std::ofstream json(settings.json_path);
  json << out.dump(1) << "\n";
  return json ? Status::Ok() : Status::InvalidArgument("cannot write " + settings.json_path);
}

}  // namespace

int main(int argc, char** argv) {
  Settings settings;
  CLI::App app{
      "compare: UCL with a crude-simulation prior against Nelder-Mead and simulated annealing on a simulated physical "
      "QRHex in reality-gap mode (the paper's Table II and Fig. 4), paired over epochs. Regret is measured against the "
      "physical model's best grid-arm mean, estimated once per --seed from fresh trials no method ran (screen every "
      "arm, re-measure the best). Every method is built per epoch with its own seed. Prints a Markdown table on "
      "stdout (cumulative regret, paired wins with a Wilcoxon signed-rank p, convergence, SR change median and mean), "
      "progress on stderr; writes an SVG of cumulative regret and optionally JSON with every trial."};
  gaitopt::bench::AddOptions(app, settings);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int status = app.exit(error);
    return status == 0 ? 0 : 2;
  }
  if (std::string why; !settings.gap.Valid(&why)) {
    std::cerr << "compare: --gap-*: " << why << "\n";
    return 2;
  }
  if (std::string why; !settings.imu.noise.Valid(&why)) {
    std::cerr << "compare: --imu-*: " << why << "\n";
    return 2;
  }
  if (const double ratio = settings.imu.rate_hz / settings.gap.mocap_rate_hz;
      !(ratio >= 1.0) || std::abs(ratio - std::round(ratio)) > 1e-9) {
    std::cerr << "compare: --imu-rate must be a whole multiple of --gap-mocap-rate\n";
    return 2;
  }
  const auto started = std::chrono::steady_clock::now();
  Result<Inputs> inputs = LoadInputs(settings);
  if (!inputs.ok()) return Fail(inputs.message());
  Outcome outcome;
  if (Status ran = RunComparison(settings, *inputs, &outcome); !ran.ok()) return Fail(ran.message());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (Status reported = Report(argc, argv, settings, *inputs, outcome, seconds); !reported.ok()) return Fail(reported.message());
  return 0;
}
