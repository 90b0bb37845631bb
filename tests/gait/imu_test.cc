// Tests of the IMU path to the cost (gait/imu.h, SpectrumOfAcceleration in gait/cost.h): the frame rotation
// and gravity removal against scipy's Rotation, the frequency-domain height spectrum against an independent
// numpy reference (tests/golden/make_imu_golden.py), a synthetic gait whose spectrum is known, and the
// errors bad IMU data gets.
#include "gait/imu.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gait/cost.h"

namespace gaitopt {
namespace {

using nlohmann::json;

json LoadGolden() {
  std::ifstream in(std::string(GAITOPT_GOLDEN_DIR) + "/imu_golden.json");
  if (!in) return nullptr;
  return json::parse(in, nullptr, /*allow_exceptions=*/false);
}

CostSettings SettingsOf(const json& settings) {
  CostSettings cost;
  cost.alpha = settings.at("alpha").get<double>();
  cost.harmonics = settings.at("harmonics").get<int>();
  cost.window_hz = settings.at("window_hz").get<double>();
  cost.settle_s = settings.at("settle_s").get<double>();
  return cost;
}

TEST(VerticalAcceleration, MatchesScipysRotationForRandomAndUnnormalisedOrientations) {
  const json golden = LoadGolden();
  ASSERT_TRUE(golden.is_object()) << "cannot read imu_golden.json";
  ASSERT_GE(golden.at("rotations").size(), 14u);
  for (const json& c : golden.at("rotations")) {
    const std::vector<double> q = c.at("q").get<std::vector<double>>(), f = c.at("f").get<std::vector<double>>();
    Result<double> a_z = VerticalAcceleration({q[0], q[1], q[2], q[3]}, {f[0], f[1], f[2]}, golden.at("gravity").get<double>());
    ASSERT_TRUE(a_z.ok()) << a_z.message();
    EXPECT_NEAR(*a_z, c.at("a_z").get<double>(), 1e-12) << c.dump();
  }
}

// The reference differentiates a moving rigid body's positions and rotations numerically (make_imu_golden.py):
// it does not use the formula under test.
TEST(SpecificForceAt, GivesTheSpecificForceAndVerticalAccelerationOfAnotherPointOfTheBody) {
  const json golden = LoadGolden();
  ASSERT_TRUE(golden.is_object()) << "cannot read imu_golden.json";
  ASSERT_GE(golden.at("lever_arms").size(), 6u);
  const auto vector = [](const json& v) { return Vector3{v.at(0).get<double>(), v.at(1).get<double>(), v.at(2).get<double>()}; };
  for (const json& c : golden.at("lever_arms")) {
    const Vector3 f = vector(c.at("f")), expected = vector(c.at("f_point"));
    const Vector3 at_point = SpecificForceAt(f, vector(c.at("omega")), vector(c.at("alpha")), vector(c.at("lever_arm")));
    // The reference's differences are good to a few 1e-6 m/s^2; the point's force differs from the IMU's by
    // 6-39 m/s^2.
    EXPECT_NEAR(at_point.x, expected.x, 2e-5) << c.dump();
    EXPECT_NEAR(at_point.y, expected.y, 2e-5) << c.dump();
    EXPECT_NEAR(at_point.z, expected.z, 2e-5) << c.dump();
    const std::vector<double> q = c.at("q").get<std::vector<double>>();
    Result<double> a_z = VerticalAcceleration({q[0], q[1], q[2], q[3]}, at_point, golden.at("gravity").get<double>());
    ASSERT_TRUE(a_z.ok()) << a_z.message();
    EXPECT_NEAR(*a_z, c.at("a_z_point").get<double>(), 2e-5) << c.dump();
  }
}

TEST(SpecificForceAt, IsTheReadingItselfWithoutALeverArm) {
  const Vector3 f{0.3, -1.2, 9.9};
  const Vector3 same = SpecificForceAt(f, {1.0, 2.0, 3.0}, {40.0, -5.0, 7.0}, {0.0, 0.0, 0.0});
  EXPECT_EQ(same.x, f.x);
  EXPECT_EQ(same.y, f.y);
  EXPECT_EQ(same.z, f.z);
}

TEST(AngularAccelerations, AreCentralDifferencesOverUnevenStampsAndOneSidedAtTheEnds) {
  // omega = (t^2, -3 t, 1): alpha = (2 t, -3, 0), which a central difference gets exactly for the
  // quadratic only on even spacing; on uneven stamps it is the secant's slope.
  const std::vector<double> t{0.0, 0.1, 0.25, 0.3, 0.3, 0.5};
  std::vector<Vector3> omega;
  for (double s : t) omega.push_back({s * s, -3.0 * s, 1.0});
  const std::vector<Vector3> alpha = AngularAccelerations(t, omega);
  ASSERT_EQ(alpha.size(), t.size());
  EXPECT_NEAR(alpha[0].x, 0.1, 1e-12);  // (0.01 - 0) / 0.1, one-sided
  EXPECT_NEAR(alpha[1].x, (0.0625 - 0.0) / 0.25, 1e-12);
  EXPECT_NEAR(alpha[2].x, (0.09 - 0.01) / 0.2, 1e-12);
  EXPECT_NEAR(alpha[3].x, (0.09 - 0.0625) / 0.05, 1e-12);
  EXPECT_NEAR(alpha[4].x, (0.25 - 0.09) / 0.2, 1e-12);
  EXPECT_NEAR(alpha[5].x, (0.25 - 0.09) / 0.2, 1e-12);
  for (const Vector3& a : alpha) {
    EXPECT_NEAR(a.y, -3.0, 1e-12);
    EXPECT_EQ(a.z, 0.0);
  }
  // Three readings at one stamp: the middle one's span is zero and the previous value stands.
  const std::vector<Vector3> repeated =
      AngularAccelerations({0.0, 0.1, 0.1, 0.1, 0.2}, {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}, {4, 4, 4}});
  EXPECT_NEAR(repeated[1].x, 20.0, 1e-9);  // (2 - 0) / 0.1
  EXPECT_EQ(repeated[2].x, repeated[1].x);
  EXPECT_NEAR(repeated[3].x, 20.0, 1e-9);  // (4 - 2) / 0.1
  EXPECT_TRUE(AngularAccelerations({1.0, 1.0, 1.0}, {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}})[1].x == 0.0);
  EXPECT_TRUE(AngularAccelerations({1.0}, {{1, 2, 3}})[0].x == 0.0);
}

TEST(VerticalAcceleration, RefusesNonFiniteInputAndAZeroQuaternionByName) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Result<double> bad = VerticalAcceleration({nan, 0, 0, 0}, {0, 0, 9.8});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("orientation is not finite"), std::string::npos) << bad.message();
  bad = VerticalAcceleration({1, 0, 0, 0}, {0, nan, 9.8});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("linear acceleration is not finite"), std::string::npos) << bad.message();
  bad = VerticalAcceleration({0, 0, 0, 0}, {0, 0, 9.8});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("not a rotation"), std::string::npos) << bad.message();
}

TEST(SpectrumOfAcceleration, MatchesTheIndependentNumpyReference) {
  const json golden = LoadGolden();
  ASSERT_TRUE(golden.is_object());
  ASSERT_GE(golden.at("spectra").size(), 4u);
  for (const json& c : golden.at("spectra")) {
    SCOPED_TRACE(c.at("name").get<std::string>());
    const json& expected = c.at("expected");
    Result<HeightSpectrum> spectrum =
        SpectrumOfAcceleration(c.at("t_s").get<std::vector<double>>(), c.at("accel_z").get<std::vector<double>>(),
                               c.at("sample_rate_hz").get<double>(), c.at("frequency_hz").get<double>(), SettingsOf(c.at("settings")));
    ASSERT_TRUE(spectrum.ok()) << spectrum.message();
    const std::vector<double> contributions = expected.at("contributions").get<std::vector<double>>();
    ASSERT_EQ(spectrum->windows.size(), contributions.size());
    double score = 0.0;
    for (std::size_t i = 0; i < contributions.size(); ++i) {
      EXPECT_NEAR(spectrum->windows[i].contribution, contributions[i], 1e-9 * contributions[i]) << "harmonic " << i + 1;
      score += spectrum->windows[i].contribution;
    }
    EXPECT_NEAR(score, expected.at("harmonic_score").get<double>(), 1e-9 * score);
    Result<double> direct = HarmonicScoreOfAcceleration(c.at("t_s").get<std::vector<double>>(), c.at("accel_z").get<std::vector<double>>(),
                                                        c.at("sample_rate_hz").get<double>(), c.at("frequency_hz").get<double>(),
                                                        SettingsOf(c.at("settings")));
    ASSERT_TRUE(direct.ok());
    EXPECT_EQ(*direct, score);
  }
}

// A gait whose height is a sum of harmonics that each fall on an FFT bin, with its exact second derivative
// as the acceleration: the spectrum from the acceleration is the height's, A_n n / 2 at harmonic n's bin and
// (to rounding) 0 elsewhere.
TEST(SpectrumOfAcceleration, RecoversTheKnownHeightSpectrumOfASyntheticGait) {
  const json golden = LoadGolden();
  ASSERT_TRUE(golden.is_object());
  const json* clean = nullptr;
  for (const json& c : golden.at("spectra"))
    if (c.at("name") == "clean_on_bins") clean = &c;
  ASSERT_NE(clean, nullptr);
  const double fs = clean->at("sample_rate_hz").get<double>(), w = clean->at("frequency_hz").get<double>();
  Result<HeightSpectrum> spectrum = SpectrumOfAcceleration(clean->at("t_s").get<std::vector<double>>(),
                                                           clean->at("accel_z").get<std::vector<double>>(), fs, w,
                                                           SettingsOf(clean->at("settings")));
  ASSERT_TRUE(spectrum.ok()) << spectrum.message();
  const auto n = static_cast<double>(clean->at("expected").at("settled").get<int>());
  const std::vector<double> amplitudes = clean->at("amplitudes_m").get<std::vector<double>>();
  std::vector<bool> harmonic_bin(spectrum->magnitude.size(), false);
  for (std::size_t h = 0; h < amplitudes.size(); ++h) {
    const double bin = (static_cast<double>(h) + 1.0) * w / spectrum->bin_hz;
    ASSERT_NEAR(bin, std::round(bin), 1e-9);
    const auto k = static_cast<std::size_t>(std::lround(bin));
    harmonic_bin[k] = true;
    EXPECT_NEAR(spectrum->magnitude[k], amplitudes[h] * n / 2.0, 1e-9 * amplitudes[h] * n) << "harmonic " << h + 1;
  }
  for (std::size_t k = 0; k < spectrum->magnitude.size(); ++k) {
    if (!harmonic_bin[k]) {
      EXPECT_LT(spectrum->magnitude[k], 1e-9 * amplitudes.back() * n) << "bin " << k;
    }
  }
  // So S is the motion-capture cost's S of the same gait's height.
  Trace trace;
  trace.sample_rate_hz = fs;
  trace.t_s = clean->at("t_s").get<std::vector<double>>();
  trace.z_m = clean->at("z_m").get<std::vector<double>>();
  trace.x_m.assign(trace.t_s.size(), 0.0);
  trace.y_m.assign(trace.t_s.size(), 0.0);
  Result<GaitMetrics> from_height = ScoreTrace(trace, w, SettingsOf(clean->at("settings")));
  ASSERT_TRUE(from_height.ok()) << from_height.message();
  double score = 0.0;
  for (const HarmonicWindow& window : spectrum->windows) score += window.contribution;
  EXPECT_NEAR(score, from_height->harmonic_score, 1e-9 * score);
}

TEST(SpectrumOfAcceleration, BadImuTracesAreRefusedByName) {
  const CostSettings settings;
  std::vector<double> t(400), a(400);
  for (std::size_t i = 0; i < t.size(); ++i) {
    t[i] = static_cast<double>(i) / 100.0;
    a[i] = std::sin(2.0 * std::numbers::pi * 3.4 * t[i]);
  }
  const auto message = [&](const std::vector<double>& times, const std::vector<double>& accel, double fs) {
    Result<HeightSpectrum> spectrum = SpectrumOfAcceleration(times, accel, fs, 3.4, settings);
    return spectrum.ok() ? std::string("ok") : spectrum.message();
  };
  EXPECT_EQ(message(t, a, 100.0), "ok");
  std::vector<double> nan_a = a;
  nan_a[123] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(t, nan_a, 100.0).find("accel_z[123] is not finite"), std::string::npos);
  EXPECT_NE(message(t, std::vector<double>(a.begin(), a.end() - 1), 100.0).find("different lengths"), std::string::npos);
  EXPECT_NE(message(t, a, 0.0).find("sample_rate_hz must be positive"), std::string::npos);
  EXPECT_NE(message({}, {}, 100.0).find("empty"), std::string::npos);
  EXPECT_NE(message(std::vector<double>(t.begin(), t.begin() + 210), std::vector<double>(a.begin(), a.begin() + 210), 100.0)
                .find("too short"),
            std::string::npos);
}

}  // namespace
}  // namespace gaitopt
