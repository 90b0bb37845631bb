// Tests of the gait cost (eqs. 2-4 of the paper): golden vectors from an independent numpy
// reference (tests/golden/make_cost_golden.py) and small behavioural checks.
#include "gait/cost.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace gaitopt {
namespace {

constexpr double kGoldenRelativeTolerance = 1e-9;

// A uniformly sampled trace with height z(t) and a straight track at the given planar velocity.
Trace MakeTrace(double sample_rate_hz, int count, const std::function<double(double)>& height_m,
                double vx_mps = 0.3, double vy_mps = 0.0) {
  Trace trace;
  trace.sample_rate_hz = sample_rate_hz;
  for (int i = 0; i < count; ++i) {
    const double t = i / sample_rate_hz;
    trace.t_s.push_back(t);
    trace.z_m.push_back(height_m(t));
    trace.x_m.push_back(vx_mps * t);
    trace.y_m.push_back(vy_mps * t);
  }
  return trace;
}

// Body height of a gait bouncing at frequency_hz and its next three harmonics, plus sensor noise.
std::function<double(double)> HarmonicHeight(double frequency_hz, double noise_m, unsigned seed) {
  auto rng = std::make_shared<std::mt19937>(seed);
  return [=](double t) {
    std::normal_distribution<double> noise(0.0, noise_m);
    double z = 0.12;
    for (int n = 1; n <= 4; ++n) z += (0.02 / n) * std::sin(2.0 * std::numbers::pi * n * frequency_hz * t);
    return z + noise(*rng);
  };
}

std::function<double(double)> NoiseHeight(double noise_m, unsigned seed) {
  auto rng = std::make_shared<std::mt19937>(seed);
  return [=](double) {
    std::normal_distribution<double> noise(0.0, noise_m);
    return 0.12 + noise(*rng);
  };
}

// Rejections must say what is wrong, so the message is checked for the name of the problem.
::testing::AssertionResult Mentions(const std::string& message, const std::string& what) {
  if (message.find(what) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << what << "\"";
}

double RelativeError(double actual, double expected) {
  if (expected == 0.0) return std::abs(actual);
  return std::abs(actual - expected) / std::abs(expected);
}

// --- Golden vectors ----------------------------------------------------------------------------------

nlohmann::json LoadGolden() {
  std::ifstream in(std::string(GAITOPT_GOLDEN_DIR) + "/cost_golden.json");
  if (!in) return nullptr;
  return nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
}

TEST(CostGolden, MatchesIndependentNumpyReference) {
  const nlohmann::json golden = LoadGolden();
  ASSERT_TRUE(golden.is_object()) << "cannot read " << GAITOPT_GOLDEN_DIR << "/cost_golden.json";
  ASSERT_GE(golden["cases"].size(), 10u);

  double worst = 0.0;
  for (const nlohmann::json& golden_case : golden["cases"]) {
    const std::string name = golden_case["name"].get<std::string>();
    SCOPED_TRACE(name);
    const nlohmann::json& recorded = golden_case["trace"];
    Trace trace;
    trace.sample_rate_hz = recorded["sample_rate_hz"].get<double>();
    trace.t_s = recorded["t_s"].get<std::vector<double>>();
    trace.z_m = recorded["z_m"].get<std::vector<double>>();
    trace.x_m = recorded["x_m"].get<std::vector<double>>();
    trace.y_m = recorded["y_m"].get<std::vector<double>>();
    const nlohmann::json& json_settings = golden_case["settings"];
    CostSettings settings;
    settings.alpha = json_settings["alpha"].get<double>();
    settings.harmonics = json_settings["harmonics"].get<int>();
    settings.window_hz = json_settings["window_hz"].get<double>();
    settings.settle_s = json_settings["settle_s"].get<double>();
    const std::optional<Taper> taper = TaperFromName(json_settings["taper"].get<std::string>());
    ASSERT_TRUE(taper.has_value());
    settings.taper = *taper;

    const Result<GaitMetrics> metrics = ScoreTrace(trace, golden_case["frequency_hz"].get<double>(), settings);
    ASSERT_TRUE(metrics.ok()) << metrics.message();
    const nlohmann::json& expected = golden_case["expected"];
    EXPECT_EQ(metrics->harmonics_used, expected["harmonics_used"].get<int>());
    const std::pair<const char*, double> checks[] = {{"harmonic_score", metrics->harmonic_score},
                                                     {"speed_mps", metrics->speed_mps},
                                                     {"reward", metrics->reward},
                                                     {"cost", metrics->cost}};
    for (const auto& [field, actual] : checks) {
      const double error = RelativeError(actual, expected[field].get<double>());
      EXPECT_LE(error, kGoldenRelativeTolerance) << field << ": got " << actual << ", numpy " << expected[field];
      worst = std::max(worst, error);
    }
  }
  RecordProperty("max_relative_error", std::to_string(worst));
  std::cout << "cost golden: max relative error " << worst << "\n";
}

// --- Harmonic score (eq. 2) -----------------------------------------------------------------------------

// The plain FFT sees the jump between a trace's first and last settled sample: a height that drifts slowly
// under the same bound fills every window's mean with that jump's leakage. The Hann taper brings both ends
// to zero, so S stays a measure of the harmonics. Drifts of 3-10 mm/s (8-28 cm over the trace) cost the
// plain S 10-35 % and the tapered S under 1 %.
TEST(HarmonicScore, HannTaperIgnoresASlowDriftOfTheHeight) {
  const auto bound = [](double drift_mps) {
    return [drift_mps](double t) {
      double z = 0.12 + drift_mps * t;
      for (int n = 1; n <= 4; ++n) z += (0.02 / n) * std::sin(2.0 * std::numbers::pi * n * 3.4 * t + n);
      return z;
    };
  };
  const auto score = [&](double drift_mps, Taper taper) {
    CostSettings settings;
    settings.taper = taper;
    const Result<GaitMetrics> metrics = ScoreTrace(MakeTrace(100.0, 3000, bound(drift_mps)), 3.4, settings);
    EXPECT_TRUE(metrics.ok()) << metrics.message();
    return metrics.ok() ? metrics->harmonic_score : 0.0;
  };
  const double plain = score(0.0, Taper::kNone), hann = score(0.0, Taper::kHann);
  for (double drift : {0.003, 0.006, 0.01}) {
    SCOPED_TRACE(drift);
    std::cout << "drift " << drift << " m/s: plain S " << score(drift, Taper::kNone) << " of " << plain << ", hann S "
              << score(drift, Taper::kHann) << " of " << hann << "\n";
    EXPECT_LT(score(drift, Taper::kNone), 0.92 * plain);
    EXPECT_NEAR(score(drift, Taper::kHann), hann, 0.01 * hann);
  }
}

// A trial scored from an IMU: S from the acceleration of the same gait whose heights MakeTrace records
// (the heights' S but for the plain FFT's end jump), mu from the track alone;
// the IMU's clock must agree with its rate.
TEST(ScoreImuTrial, ScoresSFromTheAccelerationAndTheSpeedFromTheTrack) {
  const Trace heights = MakeTrace(100.0, 3000, HarmonicHeight(3.4, 0.0, 1), 0.3, 0.05);
  ImuTrace imu;
  imu.sample_rate_hz = 500.0;
  for (int k = 0; k < 15000; ++k) {
    const double t = k / 500.0;
    double a = 0.0;
    for (int n = 1; n <= 4; ++n) {
      const double w = 2.0 * std::numbers::pi * n * 3.4;
      a -= (0.02 / n) * w * w * std::sin(w * t);
    }
    imu.t_s.push_back(t);
    imu.accel_z_mps2.push_back(a);
  }
  Trace track = heights;
  track.z_m.clear();
  const CostSettings settings;
  const Result<GaitMetrics> from_heights = ScoreTrace(heights, 3.4, settings);
  const Result<GaitMetrics> from_imu = ScoreImuTrial(track, imu, 3.4, settings);
  ASSERT_TRUE(from_heights.ok() && from_imu.ok()) << from_imu.message();
  // The plain FFT also sees the heights' jump between the trace's ends, which no acceleration has
  // (docs/RESULTS.md "Cost from an IMU"): within 5 % here, within 1 % with the Hann taper.
  EXPECT_NEAR(from_imu->harmonic_score, from_heights->harmonic_score, 0.05 * from_heights->harmonic_score);
  CostSettings hann = settings;
  hann.taper = Taper::kHann;
  const Result<GaitMetrics> hann_heights = ScoreTrace(heights, 3.4, hann), hann_imu = ScoreImuTrial(track, imu, 3.4, hann);
  ASSERT_TRUE(hann_heights.ok() && hann_imu.ok());
  EXPECT_NEAR(hann_imu->harmonic_score, hann_heights->harmonic_score, 0.01 * hann_heights->harmonic_score);
  EXPECT_DOUBLE_EQ(from_imu->speed_mps, from_heights->speed_mps);
  EXPECT_DOUBLE_EQ(from_imu->cost, -(0.5 * from_imu->speed_mps + 0.5 * from_imu->harmonic_score));
  EXPECT_EQ(from_imu->harmonics_used, 10);

  ImuTrace wrong_clock = imu;
  wrong_clock.sample_rate_hz = 400.0;
  EXPECT_TRUE(Mentions(ScoreImuTrial(track, wrong_clock, 3.4, settings).message(), "a wrong rate or clock"));
  Trace short_track = track;
  short_track.y_m.pop_back();
  EXPECT_TRUE(Mentions(ScoreImuTrial(short_track, imu, 3.4, settings).message(), "different lengths"));
  ImuTrace bad = imu;
  bad.accel_z_mps2[77] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(Mentions(ScoreImuTrial(track, bad, 3.4, settings).message(), "accel_z[77]"));
}

TEST(CostSettings, TaperNamesRoundTrip) {
  for (Taper taper : {Taper::kNone, Taper::kHann}) EXPECT_EQ(TaperFromName(TaperName(taper)), taper);
  EXPECT_FALSE(TaperFromName("hamming").has_value());
  EXPECT_FALSE(TaperFromName("").has_value());
}

TEST(HarmonicScore, PeaksAtDrivingFrequencyScoreHigherThanNoise) {
  const CostSettings settings;
  const Result<GaitMetrics> gait = ScoreTrace(MakeTrace(100.0, 3000, HarmonicHeight(3.4, 0.002, 1)), 3.4, settings);
  const Result<GaitMetrics> noise = ScoreTrace(MakeTrace(100.0, 3000, NoiseHeight(0.002, 1)), 3.4, settings);
  ASSERT_TRUE(gait.ok()) << gait.message();
  ASSERT_TRUE(noise.ok()) << noise.message();
  EXPECT_GT(gait->harmonic_score, 2.0 * noise->harmonic_score);
  // Each window of noise still has max >= mean, so S >= the number of harmonics used.
  EXPECT_GE(noise->harmonic_score, noise->harmonics_used);
}

TEST(HarmonicScore, AllZeroWindowsContributeOneEach) {
  const Result<GaitMetrics> metrics = ScoreTrace(MakeTrace(100.0, 1000, [](double) { return 0.0; }), 3.4, {});
  ASSERT_TRUE(metrics.ok()) << metrics.message();
  EXPECT_EQ(metrics->harmonics_used, 10);
  EXPECT_DOUBLE_EQ(metrics->harmonic_score, 10.0);
}

TEST(HarmonicScore, StopsAtHarmonicsWhoseWindowPassesNyquist) {
  // At 20 Hz sampling Nyquist is 10 Hz: windows end at 4.4 and 7.8 Hz, the third would end at 11.2 Hz.
  const Result<GaitMetrics> metrics = ScoreTrace(MakeTrace(20.0, 600, HarmonicHeight(3.4, 0.002, 2)), 3.4, {});
  ASSERT_TRUE(metrics.ok()) << metrics.message();
  EXPECT_EQ(metrics->harmonics_used, 2);
}

TEST(HarmonicScore, UsesOnlyTheHarmonicsAsked) {
  CostSettings settings;
  settings.harmonics = 3;
  const Result<GaitMetrics> metrics = ScoreTrace(MakeTrace(100.0, 3000, HarmonicHeight(3.4, 0.002, 3)), 3.4, settings);
  ASSERT_TRUE(metrics.ok()) << metrics.message();
  EXPECT_EQ(metrics->harmonics_used, 3);
}

TEST(HarmonicScore, IgnoresSamplesBeforeSettleTime) {
  Trace trace = MakeTrace(100.0, 3000, HarmonicHeight(3.4, 0.002, 4));
  const Result<GaitMetrics> clean = ScoreTrace(trace, 3.4, {});
  for (std::size_t i = 0; i < 200; ++i) trace.z_m[i] = (i % 7) * 0.5;  // start-up transient before 2 s
  const Result<GaitMetrics> with_transient = ScoreTrace(trace, 3.4, {});
  ASSERT_TRUE(clean.ok() && with_transient.ok());
  EXPECT_EQ(clean->harmonic_score, with_transient->harmonic_score);
}

TEST(HarmonicScore, UnchangedByConstantHeightOffset) {
  const Trace trace = MakeTrace(100.0, 3000, HarmonicHeight(3.4, 0.002, 5));
  Trace raised = trace;
  for (double& z : raised.z_m) z += 0.3;
  const Result<GaitMetrics> low = ScoreTrace(trace, 3.4, {});
  const Result<GaitMetrics> high = ScoreTrace(raised, 3.4, {});
  ASSERT_TRUE(low.ok() && high.ok());
  EXPECT_NEAR(low->harmonic_score, high->harmonic_score, 1e-9 * low->harmonic_score);
}

// --- Ground speed and reward (eqs. 3-4) -----------------------------------------------------------------

TEST(GroundSpeed, IsNetPlanarDisplacementOverTime) {
  const Result<GaitMetrics> metrics =
      ScoreTrace(MakeTrace(100.0, 1000, NoiseHeight(0.002, 6), /*vx_mps=*/0.3, /*vy_mps=*/-0.4), 3.4, {});
  ASSERT_TRUE(metrics.ok()) << metrics.message();
  EXPECT_NEAR(metrics->speed_mps, 0.5, 1e-12);
}

TEST(GroundSpeed, OutAndBackCountsAsStandingStill) {
  Trace trace = MakeTrace(100.0, 1001, NoiseHeight(0.002, 7));
  // After the 2 s settle time: 4 m out and 4 m back again over the remaining 8 s.
  for (std::size_t i = 0; i < trace.t_s.size(); ++i) trace.x_m[i] = 4.0 - std::abs(trace.t_s[i] - 6.0);
  const Result<GaitMetrics> metrics = ScoreTrace(trace, 3.4, {});
  ASSERT_TRUE(metrics.ok()) << metrics.message();
  EXPECT_NEAR(metrics->speed_mps, 0.0, 1e-12);
}

TEST(GroundSpeed, MeasuredFromFirstSampleAfterSettle) {
  Trace trace = MakeTrace(100.0, 1200, NoiseHeight(0.002, 8), 0.0);
  // Standing until 2 s, then 0.25 m/s forward: the standing part must not dilute the speed.
  for (std::size_t i = 0; i < trace.t_s.size(); ++i) trace.x_m[i] = 0.25 * std::max(0.0, trace.t_s[i] - 2.0);
  const Result<GaitMetrics> metrics = ScoreTrace(trace, 3.4, {});
  ASSERT_TRUE(metrics.ok()) << metrics.message();
  EXPECT_NEAR(metrics->speed_mps, 0.25, 1e-12);
}

TEST(Reward, AlphaTradesSpeedAgainstHarmonicStructure) {
  const Trace trace = MakeTrace(100.0, 3000, HarmonicHeight(3.4, 0.002, 9), 0.4);
  CostSettings settings;
  settings.alpha = 0.0;
  const Result<GaitMetrics> speed_only = ScoreTrace(trace, 3.4, settings);
  settings.alpha = 1.0;
  const Result<GaitMetrics> structure_only = ScoreTrace(trace, 3.4, settings);
  settings.alpha = 0.25;
  const Result<GaitMetrics> mixed = ScoreTrace(trace, 3.4, settings);
  ASSERT_TRUE(speed_only.ok() && structure_only.ok() && mixed.ok());
  EXPECT_DOUBLE_EQ(speed_only->reward, speed_only->speed_mps);
  EXPECT_DOUBLE_EQ(structure_only->reward, structure_only->harmonic_score);
  EXPECT_DOUBLE_EQ(mixed->reward, 0.75 * mixed->speed_mps + 0.25 * mixed->harmonic_score);
  EXPECT_EQ(mixed->cost, -mixed->reward);
}

TEST(OperatorSpeed, IsTheMeasuredDistanceOverTheTimeAfterSettlingAndKeepsS) {
  const Trace trace = MakeTrace(100.0, 3000, HarmonicHeight(3.4, 0.002, 9), 0.4);
  CostSettings settings;
  settings.alpha = 0.25;
  settings.settle_s = 2.0;
  const Result<GaitMetrics> tracked = ScoreTrace(trace, 3.4, settings);
  ASSERT_TRUE(tracked.ok());
  const Result<GaitMetrics> measured = WithOperatorSpeed(*tracked, 8.4, 30.0, settings);
  ASSERT_TRUE(measured.ok()) << measured.message();
  EXPECT_DOUBLE_EQ(measured->speed_mps, 8.4 / 28.0);
  EXPECT_EQ(measured->harmonic_score, tracked->harmonic_score);
  EXPECT_DOUBLE_EQ(measured->reward, 0.75 * 0.3 + 0.25 * tracked->harmonic_score);
  EXPECT_EQ(measured->cost, -measured->reward);
  // The trace's own speed is the same quantity: 0.4 m/s over its settled part.
  EXPECT_NEAR(tracked->speed_mps, 0.4, 1e-9);
  EXPECT_NE(WithOperatorSpeed(*tracked, -1.0, 30.0, settings).message().find("operator's distance must be finite and >= 0"),
            std::string::npos);
  EXPECT_NE(WithOperatorSpeed(*tracked, 1.0, 2.0, settings).message().find("no time between settle_s 2 s"),
            std::string::npos);
}

// --- Rejections -----------------------------------------------------------------------------------------

Trace GoodTrace() { return MakeTrace(100.0, 1000, NoiseHeight(0.002, 10)); }

TEST(ScoreTraceRejects, EmptyTrace) {
  Trace trace;
  trace.sample_rate_hz = 100.0;
  const Result<GaitMetrics> metrics = ScoreTrace(trace, 3.4, {});
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "empty"));
}

TEST(ScoreTraceRejects, VectorsOfDifferentLengths) {
  Trace trace = GoodTrace();
  trace.y_m.pop_back();
  const Result<GaitMetrics> metrics = ScoreTrace(trace, 3.4, {});
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "different lengths"));
  EXPECT_TRUE(Mentions(metrics.message(), "y_m 999"));
}

TEST(ScoreTraceRejects, NanHeightNamingVectorAndIndex) {
  Trace trace = GoodTrace();
  trace.z_m[417] = std::numeric_limits<double>::quiet_NaN();
  const Result<GaitMetrics> metrics = ScoreTrace(trace, 3.4, {});
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "z_m[417]"));
}

TEST(ScoreTraceRejects, InfiniteTrackSampleEvenBeforeSettle) {
  Trace trace = GoodTrace();
  trace.x_m[3] = std::numeric_limits<double>::infinity();
  const Result<GaitMetrics> metrics = ScoreTrace(trace, 3.4, {});
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "x_m[3]"));
}

TEST(ScoreTraceRejects, NonFiniteTime) {
  Trace trace = GoodTrace();
  trace.t_s[999] = std::numeric_limits<double>::quiet_NaN();
  const Result<GaitMetrics> metrics = ScoreTrace(trace, 3.4, {});
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "t_s[999]"));
}

TEST(ScoreTraceRejects, NonPositiveSampleRate) {
  for (double rate : {0.0, -100.0, std::numeric_limits<double>::quiet_NaN()}) {
    Trace trace = GoodTrace();
    trace.sample_rate_hz = rate;
    const Result<GaitMetrics> metrics = ScoreTrace(trace, 3.4, {});
    ASSERT_FALSE(metrics.ok());
    EXPECT_TRUE(Mentions(metrics.message(), "sample_rate_hz"));
  }
}

TEST(ScoreTraceRejects, BadDrivingFrequency) {
  for (double frequency : {0.0, -3.4, std::numeric_limits<double>::infinity()}) {
    const Result<GaitMetrics> metrics = ScoreTrace(GoodTrace(), frequency, {});
    ASSERT_FALSE(metrics.ok());
    EXPECT_TRUE(Mentions(metrics.message(), "frequency_hz"));
  }
}

TEST(ScoreTraceRejects, InvalidSettingsNamingTheField) {
  CostSettings settings;
  settings.alpha = 1.5;
  const Result<GaitMetrics> metrics = ScoreTrace(GoodTrace(), 3.4, settings);
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "alpha"));
}

TEST(ScoreTraceRejects, FewerThanSixteenSamplesAfterSettle) {
  // At 100 Hz the samples from 2.00 s on are 2.00, 2.01, ...: 215 samples leave 15 of them, 216 leave 16.
  // Driving at 6.25 Hz puts every harmonic on a bin of the 16-point spectrum, so only the count can fail.
  const Result<GaitMetrics> fifteen = ScoreTrace(MakeTrace(100.0, 215, NoiseHeight(0.002, 11)), 6.25, {});
  ASSERT_FALSE(fifteen.ok());
  EXPECT_TRUE(Mentions(fifteen.message(), "too short"));
  EXPECT_TRUE(Mentions(fifteen.message(), "15 samples"));
  const Result<GaitMetrics> sixteen = ScoreTrace(MakeTrace(100.0, 216, NoiseHeight(0.002, 11)), 6.25, {});
  EXPECT_TRUE(sixteen.ok()) << sixteen.message();
}

TEST(ScoreTraceRejects, SettleTimeAfterEndOfTrace) {
  CostSettings settings;
  settings.settle_s = 100.0;
  const Result<GaitMetrics> metrics = ScoreTrace(GoodTrace(), 3.4, settings);
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "0 samples"));
}

TEST(ScoreTraceRejects, WindowNarrowerThanBinSpacing) {
  // 16 samples at 100 Hz: bins every 6.25 Hz, none inside [2.4, 4.4] Hz.
  CostSettings settings;
  settings.settle_s = 0.0;
  const Result<GaitMetrics> metrics = ScoreTrace(MakeTrace(100.0, 16, NoiseHeight(0.002, 12)), 3.4, settings);
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "too short for window_hz"));
}

TEST(ScoreTraceRejects, SampleRateTooLowForFirstHarmonic) {
  // Nyquist 4 Hz: the first window already ends at 4.4 Hz.
  const Result<GaitMetrics> metrics = ScoreTrace(MakeTrace(8.0, 200, NoiseHeight(0.002, 13)), 3.4, {});
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "Nyquist"));
}

TEST(ScoreTraceRejects, TimeThatDoesNotAdvance) {
  Trace trace = GoodTrace();
  std::fill(trace.t_s.begin() + 200, trace.t_s.end(), 2.0);  // a capture whose clock froze at the settle time
  const Result<GaitMetrics> metrics = ScoreTrace(trace, 3.4, {});
  ASSERT_FALSE(metrics.ok());
  EXPECT_TRUE(Mentions(metrics.message(), "t_s must increase"));
}

// --- Settings -------------------------------------------------------------------------------------------

TEST(CostSettings, DefaultsAreValidForPaperGait) {
  std::string why;
  EXPECT_TRUE(CostSettings{}.Valid(3.4, &why)) << why;
  EXPECT_TRUE(CostSettings{}.Valid(3.4, nullptr));
}

TEST(CostSettings, RejectsEachOutOfRangeFieldByName) {
  struct Case {
    CostSettings settings;
    const char* field;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Case cases[] = {
      {{.alpha = -0.1}, "alpha"},       {{.alpha = 1.01}, "alpha"},         {{.alpha = nan}, "alpha"},
      {{.harmonics = 0}, "harmonics"},  {{.harmonics = 51}, "harmonics"},   {{.window_hz = 0.0}, "window_hz"},
      {{.window_hz = 3.4}, "window_hz"}, {{.window_hz = nan}, "window_hz"}, {{.settle_s = -1.0}, "settle_s"},
      {{.settle_s = std::numeric_limits<double>::infinity()}, "settle_s"},
  };
  for (const Case& c : cases) {
    std::string why;
    EXPECT_FALSE(c.settings.Valid(3.4, &why)) << c.field;
    EXPECT_TRUE(Mentions(why, c.field));
    EXPECT_FALSE(c.settings.Valid(3.4, nullptr));
  }
}

TEST(CostSettings, WindowMustBeStrictlyBelowDrivingFrequency) {
  CostSettings settings;
  settings.window_hz = 1.0;
  EXPECT_TRUE(settings.Valid(1.0001, nullptr));
  EXPECT_FALSE(settings.Valid(1.0, nullptr));
  EXPECT_FALSE(settings.Valid(0.5, nullptr));
}

// --- Distance and specific resistance -------------------------------------------------------------------

TEST(DistanceTravelled, EmptyTraceIsZero) { EXPECT_EQ(DistanceTravelled(Trace{}), 0.0); }

TEST(DistanceTravelled, IsNetPlanarDistanceOverWholeTrace) {
  Trace trace;
  trace.x_m = {1.0, 7.0, 4.0};
  trace.y_m = {2.0, -5.0, 6.0};
  trace.t_s = {0.0, 1.0, 2.0};
  trace.z_m = {0.1, 0.1, 0.1};
  EXPECT_DOUBLE_EQ(DistanceTravelled(trace), 5.0);
}

TEST(SpecificResistance, IsEnergyOverWeightTimesDistance) {
  const std::optional<double> eps = SpecificResistance(/*energy_j=*/981.0, /*mass_kg=*/10.0, /*distance_m=*/5.0);
  ASSERT_TRUE(eps.has_value());
  EXPECT_DOUBLE_EQ(*eps, 981.0 / (10.0 * kGravity * 5.0));
  EXPECT_NEAR(*eps, 2.0, 1e-12);
}

TEST(SpecificResistance, UndefinedUnderOneCentimetre) {
  EXPECT_FALSE(SpecificResistance(100.0, 10.0, 0.0099).has_value());
  EXPECT_TRUE(SpecificResistance(100.0, 10.0, 0.01).has_value());
}

TEST(SpecificResistance, UndefinedForNonPositiveOrNonFiniteInputs) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(SpecificResistance(0.0, 10.0, 5.0).has_value());
  EXPECT_FALSE(SpecificResistance(-1.0, 10.0, 5.0).has_value());
  EXPECT_FALSE(SpecificResistance(100.0, 0.0, 5.0).has_value());
  EXPECT_FALSE(SpecificResistance(100.0, -10.0, 5.0).has_value());
  EXPECT_FALSE(SpecificResistance(100.0, 10.0, -5.0).has_value());
  EXPECT_FALSE(SpecificResistance(nan, 10.0, 5.0).has_value());
  EXPECT_FALSE(SpecificResistance(100.0, inf, 5.0).has_value());
  EXPECT_FALSE(SpecificResistance(100.0, 10.0, inf).has_value());
}

}  // namespace
}  // namespace gaitopt
