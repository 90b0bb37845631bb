// The IMU scoring of the comparison bench keeps its trials paired with capture-only ones: the same robot
// seed gives the same capture cost, trial after trial, and the IMU's cost is told beside it.
#include "tests/bench/bench_trials.h"

#include <gtest/gtest.h>

#include "study/study.h"

namespace gaitopt::bench {
namespace {

StudyConfig BoundStudy() {
  Result<StudyConfig> config = ParseStudy(R"({
    "name": "pairing", "algorithm": {"name": "random"}, "budget": 3,
    "space": [{"name": "duty", "lower": 0.4, "upper": 0.7, "steps": 4}],
    "gait": {"frequency_hz": 3.4, "sweep_rad": 1.5, "offset_rad": 0.2},
    "trial": {"duration_s": 12, "sample_rate_hz": 100, "settle_s": 2}
  })");
  EXPECT_TRUE(config.ok()) << config.message();
  return *config;
}

TEST(RunTrial, ScoringFromTheImuLeavesTheCaptureAndTheRobotsDrawsAsTheyWere) {
  const StudyConfig config = BoundStudy();
  const sim::ModelParams params;
  sim::RealityGapOptions options;
  options.seed = 17;
  sim::RealityGap plain(options), with_imu(options);
  const ImuScoring imu;  // 500 Hz, the consumer part's noise
  for (double duty : {0.4, 0.5, 0.6, 0.7}) {
    SCOPED_TRACE(duty);
    const Point point = {duty};
    const Trial captured = RunTrial(config, point, params, &plain);
    const Trial scored = RunTrial(config, point, params, &with_imu, &imu, 99);
    ASSERT_TRUE(captured.cost.has_value());
    ASSERT_TRUE(scored.cost.has_value());
    EXPECT_EQ(*scored.cost, *captured.cost);  // bit for bit: the same frames, noise and heating
    EXPECT_EQ(scored.specific_resistance, captured.specific_resistance);
    EXPECT_FALSE(captured.imu_cost.has_value());
    EXPECT_EQ(captured.told_cost(), captured.cost);
    ASSERT_TRUE(scored.imu_cost.has_value());
    EXPECT_EQ(scored.told_cost(), scored.imu_cost);
    EXPECT_NE(*scored.imu_cost, *scored.cost);
    EXPECT_LT(*scored.imu_cost, 0.0);  // a reward of speed and S, both positive
  }
  EXPECT_EQ(plain.winding_temperature_rise_k(), with_imu.winding_temperature_rise_k());
}

TEST(RunTrial, RefusesAnImuRateThatIsNotAMultipleOfTheCaptureRate) {
  const StudyConfig config = BoundStudy();
  sim::RealityGap robot(sim::RealityGapOptions{});
  ImuScoring imu;
  imu.rate_hz = 250.0;
  const Trial trial = RunTrial(config, {0.5}, sim::ModelParams{}, &robot, &imu, 1);
  EXPECT_FALSE(trial.cost.has_value());
  EXPECT_FALSE(trial.imu_cost.has_value());
}

}  // namespace
}  // namespace gaitopt::bench
