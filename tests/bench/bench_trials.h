// Trials on the simulated QRHex for the comparison bench (tests/bench/compare): one trial scored as the
// server scores it, a session of trials on one reality-gap robot, the seed streams that keep the robots
// and optimisers of the comparison independent, and a small parallel loop. Errors are values (a failed
// trial has no cost); nothing here throws. RunTrial and RunSession may be called from any thread, each
// call with its own robot.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/optimizer.h"
#include "study/study.h"
#include "sim-agent/imu_model.h"
#include "sim-agent/qrhex_model.h"
#include "sim-agent/reality_gap.h"

namespace gaitopt::bench {

// One completed (or failed) trial.
struct Trial {
  gaitopt::Point point;
  std::optional<double> cost;                 // from motion capture; nullopt: the trial failed (diverged or unscorable)
  std::optional<double> specific_resistance;  // nullopt: failed or under 1 cm travelled
  std::optional<double> imu_cost;             // the same trial scored from its simulated IMU (ImuScoring), if asked
  // What the optimiser is told: the IMU's cost when the trial was scored from it, else the capture's.
  std::optional<double> told_cost() const { return imu_cost ? imu_cost : cost; }
};

// A trial scored from an on-board IMU as well: the model is recorded at rate_hz (a whole multiple of the
// capture rate; the capture is made from every (rate_hz / capture rate)-th sample, so it is the one a
// capture-only trial gets), the IMU is simulated with `noise` (sim-agent/imu_model.h), and S comes from its
// vertical acceleration (HarmonicScoreOfAcceleration) with the study's cost settings. The speed term is
// the capture's: the net distance over the time, as an operator's timed distance would give it.
struct ImuScoring {
  double rate_hz = 500.0;
  sim::ImuNoise noise;
  sim::ImuMount mount;     // where the IMU sits on the body (default: the body centre)
  bool lever_arm = false;  // move its readings to the centre with its gyroscope (a robot's imu.lever_arm_m)
};

// Runs the study's gait at point on params (on the robot `gap` when not null, which it advances: battery,
// friction, jitter and motion-capture draws, motor heating) and scores it with the study's cost. With imu
// (which needs gap) the trial is also scored from its IMU, whose noise is drawn from imu_seed.
Trial RunTrial(const gaitopt::StudyConfig& config, const gaitopt::Point& point, const sim::ModelParams& params,
               sim::RealityGap* gap, const ImuScoring* imu = nullptr, std::uint64_t imu_seed = 0);

// The gaits in order, one trial each, on one fresh robot (gap with gap.seed = robot_seed): the motors heat
// from trial to trial as in an epoch.
std::vector<Trial> RunSession(const gaitopt::StudyConfig& config, const std::vector<gaitopt::Point>& gaits,
                              const sim::ModelParams& physical, sim::RealityGapOptions gap, std::uint64_t robot_seed);

// The streams of DeriveSeed. Each kind of robot and each optimiser draws from its own, so that no two
// stages of the comparison share a random sequence.
enum SeedStream : std::uint64_t {
  kEpochRobot = 1,        // epoch e's robot: the same for every method (common random numbers)
  kValidationRobot = 2,   // epoch e's start and end specific-resistance robot
  kReferenceScreenRobot = 4,
  kReferenceRemeasureRobot = 5,
  kReferenceShuffle = 6,  // the order in which the reference's trials are spread over its robots
  kOptimizer = 7,         // per method and epoch, see OptimizerSeed
  kImuNoise = 8,          // per epoch robot and trial: the simulated IMU's noise
};

// splitmix64 of a mix of the inputs: independent seeds for each (stream, index) of a base seed.
std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index);

// The optimiser seed of `method` in epoch `epoch`: independent across methods and epochs, and independent
// of the order in which methods are listed. Below 2^53, so JSON readers that use doubles keep it exact.
std::uint64_t OptimizerSeed(std::uint64_t seed, const std::string& method, int epoch);

// The mean specific resistance of the trials that have one; nullopt when none has.
std::optional<double> MeanSpecificResistance(const std::vector<Trial>& trials);

// The reality-gap options (all but the seed) keyed by their field names.
nlohmann::ordered_json RealityGapJson(const sim::RealityGapOptions& gap);

// Runs task(0 .. count - 1) on `jobs` threads, reporting progress on stderr under `label`.
void ParallelFor(int count, int jobs, const std::string& label, const std::function<void(int)>& task);

}  // namespace gaitopt::bench
