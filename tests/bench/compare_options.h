// The command line of tests/bench/compare: its settings, their defaults and ranges, and the physical
// robot it runs when no --physical-model is given. Used by compare.cc only.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "sim-agent/qrhex_model.h"
#include "sim-agent/reality_gap.h"
#include "tests/bench/bench_trials.h"
#include "tests/bench/compare_report.h"
#include "tests/bench/reference.h"

namespace gaitopt::bench {

struct Settings {
  int epochs = 20;
  int trials = 20;
  std::uint64_t seed = 1;
  int jobs = 2;
  int validation_trials = 10;
  ReferenceOptions reference;  // its seed, gap, session_trials and jobs are set from the fields here
  sim::RealityGapOptions gap;  // every robot's options; each robot gets its own seed
  ConvergenceRule convergence;
  std::vector<std::string> methods = {"ucl", "nelder-mead", "annealing"};
  std::string study_file, crude_model_file, physical_model_file;
  std::vector<std::string> algorithm_settings;  // "METHOD=JSON": a JSON object merged into "algorithm"
  std::string height_source = "mocap";  // "imu": the optimisers are told each trial's cost from its IMU
  ImuScoring imu;
  std::string svg_path = "regret.svg";
  std::string json_path, reference_cache;
};

// Adds every option of compare to app, writing into settings (which must outlive the parse).
void AddOptions(CLI::App& app, Settings& settings);

// The physical robot when no --physical-model is given: the crude model with its calibration
// parameters gamma off the way a real robot's are (stiffer legs, more bearing friction, a weaker motor,
// heavier legs) and the battery 1 cm forward. Chosen once, before any comparison was run.
sim::ModelParams DefaultPhysical(sim::ModelParams crude);

}  // namespace gaitopt::bench
