// Study files: what a lab writes to start a study, parsed and validated into a StudyConfig.
// Validation errors name the field by its JSON path and give the allowed range, e.g.
// "space[1].upper: must be greater than lower (0.3), got 0.2". Unknown keys are rejected so a typo
// never silently falls back to a default.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gait/buehler_clock.h"
#include "gait/cost.h"
#include "gait/status.h"
#include "gait/trial_limits.h"

namespace gaitopt {

// A point of a study's space: one value per parameter, in the space's order, in natural units.
using Point = std::vector<double>;

// Gait parameters a study may search over; the rest of the gait is fixed by the "gait" section.
inline constexpr std::array<const char*, 4> kSearchableParameters = {"duty", "sweep_rad", "offset_rad",
                                                                     "frequency_hz"};

// A scalar field of the Buehler gait as studies name it, with the values BuehlerGait::Valid allows.
struct GaitField {
  const char* name;
  double BuehlerGait::*member;
  double lower, upper;
  bool lower_open, upper_open;  // whether lower / upper themselves are excluded
};
// The four fields, in kSearchableParameters order.
const std::array<GaitField, 4>& GaitFields();
// The field called name, or nullptr.
const GaitField* FindGaitField(std::string_view name);
// Sets the field called name; false (and nothing set) when no field has that name.
bool SetGaitField(BuehlerGait* gait, std::string_view name, double value);

struct ParameterRange {
  std::string name;
  double lower = 0.0;
  double upper = 0.0;
  int steps = 2;  // grid resolution: `steps` evenly spaced values from lower to upper inclusive
  // The index-th grid value; the last is exactly `upper` (the formula can miss it by an ulp).
  double GridValue(int index) const {
    return index == steps - 1 ? upper : lower + (upper - lower) * index / (steps - 1);
  }
};

struct TrialSettings {
  double duration_s = 30.0;
  double sample_rate_hz = 100.0;
  double settle_s = 2.0;
  double lease_grace_s = 30.0;  // lease deadline = issue time + duration + grace
  // A result whose late_feedback_fraction exceeds this is marked (a timing_degraded event, `trials`):
  // its drivers, or the emulator standing in for them, fell behind real time while it ran.
  double max_late_feedback_fraction = 0.05;
};

// "algorithm" settings of a nelder-mead study (scipy's names and defaults). Without an initial simplex
// the optimiser starts from the best d+1 gaits of the prior study.
struct NelderMeadSettings {
  std::vector<std::vector<double>> initial_simplex;  // d+1 points in space order inside the box, or empty
  double xatol = 1e-4;  // stop when every vertex is within xatol of the best in every coordinate...
  double fatol = 1e-4;  // ...and every vertex's cost within fatol of the best cost
};

// "algorithm" settings of an annealing study (the paper's Algorithm 1: T0 = 1, Tmin = 0.05, cooling 0.87).
struct AnnealingSettings {
  double t0 = 1.0;
  double t_min = 0.05;
  double cooling = 0.87;
  // "prior": start at the prior's best gait; "random": uniform in the box (from the study's seed). Empty
  // means "prior" when the study has a prior, else "random"; ParseStudy always fills it in.
  std::string initial;
};

// "algorithm" settings of a ucl study (server/ucl.h says how they are used).
struct UclSettings {
  // "argmax": the arm with the largest UCL index Q (ties drawn from the study's seed). "softmax": an arm
  // drawn with probability proportional to exp((Q - max Q) / temperature), from the study's seed.
  std::string policy = "argmax";
  double temperature = 0.1;  // softmax only; in standardised reward units, > 0
  // Q = mu + exploration * w_t * sigma * PhiInverse(1 - 1/(K t)), w_t = UclHorizonWeight(t, horizon)
  // (server/ucl_index.h): with horizon H > 0 the exploration term falls linearly to 1/H at ask H and is 0
  // after it; 0 keeps it
  // (the paper's UCL, with exploration 1). -1 until ParseStudy resolves it: the budget with a prior study,
  // 0 without (README "The ucl optimiser" says why). Studies stored before these settings existed have 1
  // and 0 (schema v9).
  double exploration = 1.0;
  int horizon = -1;
  // "exclude": an arm whose failed trials outnumber its results is not proposed again while another arm
  // can be (a gait the robot cannot run, or stops for safety, is not tried again and again); "retry": a
  // failure only frees the arm. Studies stored before the setting existed have "retry" (schema v9).
  std::string failed_arms = "exclude";
  int refit_every = 1;       // 0: never refit the hyper-parameters; k: refit after every k-th observation
  int fit_starts = 5;        // L-BFGS starts of every hyper-parameter fit (prior and refits)
  // With a prior study: "affine" (robot = rho * sim + b + discrepancy) or "plain" (the paper's: the
  // simulation's posterior mean as the prior mean). Ignored without a prior.
  std::string prior_model = "affine";
  // With the affine prior: "full" trusts the prior's model throughout (the horizon as it is); "evidence"
  // weighs the prior's model by its probability against a model without the prior, from the robot's data
  // (server/ucl.h): the horizon, (rho, b)'s prior and the kernel follow it. "full" is the default
  // (docs/RESULTS.md "Trusting a prior by its evidence" says why), so stored studies without it keep it.
  std::string prior_trust = "full";
  // Space-filling arms the study starts with; -1 until ParseStudy resolves it: 2 d without a prior, 0 with.
  int initial_design = -1;
};

struct StudyConfig {
  std::string name;
  std::string algorithm = "random";  // "random", "grid", "nelder-mead", "annealing" or "ucl"
  std::uint64_t seed = 1;
  int repeats = 1;  // grid: how many times each arm is run
  NelderMeadSettings nelder_mead;  // nelder-mead only
  AnnealingSettings annealing;     // annealing only
  UclSettings ucl;                 // ucl only
  int budget = 0;   // completed trials the study needs
  std::vector<ParameterRange> space;
  BuehlerGait gait;  // fixed gait settings; searched fields are overwritten per point
  TrialSettings trial;
  CostSettings cost;
  // cost.noise_sd: the trial-to-trial sd of C at a fixed gait as the lab knows it (cost units), a floor for
  // the GP's noise; 0 when not stated.
  double noise_sd = 0.0;
  std::optional<std::string> prior_study;

  // Number of arms of the grid (product of steps).
  std::int64_t GridSize() const;
  // The gait a point of the space stands for (point values in space order).
  BuehlerGait GaitAt(const std::vector<double>& point) const;
  std::vector<std::string> ParameterNames() const;
  // True when every value is in its range and the settings agree with each other; else false with *why
  // naming the first bad field by its study-file path and the allowed range, as ParseStudy reports it.
  // Configs read from a file and configs built in code (benchmarks, tests) go through this one check.
  bool Valid(std::string* why) const;
};

// The index of the first vertex that lies (to 1e-9 of the box scaled to the unit cube) in the affine
// hull of the vertices before it, or nullopt when they are affinely independent. A degenerate simplex
// can never leave that hull.
std::optional<std::size_t> FirstAffinelyDependentVertex(const std::vector<Point>& vertices,
                                                         const std::vector<double>& lower,
                                                         const std::vector<double>& upper);

// Reads a study file without checking any value's range: JSON types, required and unknown keys, and the
// defaults filled in (some depend on other fields, e.g. a grid's budget is its sweep).
Result<StudyConfig> ReadStudy(const std::string& json_text);
// ReadStudy, then Valid: what every program uses to accept a study file.
Result<StudyConfig> ParseStudy(const std::string& json_text);
// The normalised JSON of a config (every key present), as stored in the database. ParseStudy of it
// gives back the same config.
std::string StudyToJson(const StudyConfig& config);

}  // namespace gaitopt
