// The battery's energy over a gait: the trapezoid rule on -voltage * current, cut at the window's ends,
// checked against integrals known in closed form; readings that do not cover the window are refused.
#include "robot-agent/power_source.h"

#include <gtest/gtest.h>

#include <vector>

namespace gaitopt::robot {
namespace {

// Readings every dt from t0 of a pack at `volts` drawing power p(t) (W).
template <typename Power>
std::vector<PowerSample> Readings(double t0, double t1, double dt, double volts, Power p) {
  std::vector<PowerSample> readings;
  for (double t = t0; t <= t1 + 1e-12; t += dt) readings.push_back({t, volts, -p(t) / volts});
  return readings;
}

TEST(BatteryEnergy, ConstantAndLinearPowerAreIntegratedExactly) {
  // 80 W for 4 s: 320 J, whatever the cut of the window between readings.
  auto constant = Readings(99.0, 106.0, 0.02, 16.0, [](double) { return 80.0; });
  EXPECT_NEAR(*BatteryEnergy(constant, 100.005, 104.005, 0.5), 320.0, 1e-9);
  // p(t) = 10 (t - 100) W over [100, 104]: 80 J; the trapezoid rule is exact for a linear power.
  auto linear = Readings(99.0, 106.0, 0.05, 14.8, [](double t) { return 10.0 * (t - 100.0); });
  EXPECT_NEAR(*BatteryEnergy(linear, 100.0, 104.0, 0.5), 80.0, 1e-9);
  EXPECT_NEAR(*BatteryEnergy(linear, 100.013, 103.987, 0.5), 5.0 * (3.987 * 3.987 - 0.013 * 0.013), 1e-9);
}

TEST(BatteryEnergy, ChargingCountsAgainstTheDrawnEnergy) {
  auto readings = Readings(0.0, 2.0, 0.1, 12.0, [](double t) { return t < 0.95 ? 50.0 : -10.0; });
  // Drawn at 50 W, then charged at 10 W; the step falls in one 0.1 s interval, a trapezoid at the mean
  // 20 W: 0.9 * 50 + 0.1 * 20 + 1.0 * (-10) = 37 J.
  EXPECT_NEAR(*BatteryEnergy(readings, 0.0, 2.0, 0.5), 37.0, 1e-9);
  EXPECT_DOUBLE_EQ((PowerSample{0.0, 16.0, -2.5}.drawn_w()), 40.0);
}

TEST(BatteryEnergy, ReadingsThatDoNotCoverTheGaitOrHaveAGapAreRefused) {
  auto readings = Readings(100.0, 103.0, 0.02, 16.0, [](double) { return 80.0; });
  Result<double> short_ = BatteryEnergy(readings, 100.0, 104.0, 0.5);
  ASSERT_FALSE(short_.ok());
  EXPECT_NE(short_.message().find("do not cover the gait's 4.000 s"), std::string::npos) << short_.message();
  EXPECT_FALSE(BatteryEnergy({}, 0.0, 1.0, 0.5).ok());
  std::vector<PowerSample> gap = {{0.0, 16.0, -1.0}, {0.2, 16.0, -1.0}, {1.2, 16.0, -1.0}, {1.4, 16.0, -1.0}};
  Result<double> gapped = BatteryEnergy(gap, 0.1, 1.3, 0.5);
  ASSERT_FALSE(gapped.ok());
  EXPECT_NE(gapped.message().find("1.000 s gap"), std::string::npos) << gapped.message();
}

}  // namespace
}  // namespace gaitopt::robot
