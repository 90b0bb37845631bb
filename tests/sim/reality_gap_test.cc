// The reality-gap mode: deterministic for a seed, different across seeds, and each perturbation changes
// what it should (battery shift pitches the standing robot, heating derates the torque limit trial after
// trial, friction and start angles vary, motion capture adds millimetre noise at 100 Hz).
#include "sim-agent/reality_gap.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <numeric>
#include <vector>

#include "gait/buehler_clock.h"
#include "sim-agent/sim_body.h"

namespace gaitopt::sim {
namespace {

const BuehlerGait kBound = BoundGait(3.4, 0.5, 1.0, -0.5);

double Sd(const std::vector<double>& v) {
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double sum = 0.0;
  for (double x : v) sum += (x - mean) * (x - mean);
  return std::sqrt(sum / (v.size() - 1));
}

// A record of a trial that used `copper_w_per_motor` of copper loss for duration_s, with a flat trace.
TrialRecord SyntheticRecord(double copper_w_per_motor, double duration_s, double rate_hz) {
  TrialRecord record;
  record.copper_loss_j = copper_w_per_motor * kLegCount * duration_s;
  record.trace.sample_rate_hz = rate_hz;
  for (long long k = 0; k < std::llround(duration_s * rate_hz); ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    record.trace.t_s.push_back(t);
    record.trace.x_m.push_back(t);
    record.trace.z_m.push_back(0.1);
    record.trace.y_m.push_back(0.0);
  }
  return record;
}

TEST(RealityGapOptions, DefaultsAreValidAndABadFieldIsNamedWithItsRange) {
  std::string why;
  EXPECT_TRUE(RealityGapOptions{}.Valid(&why)) << why;
  RealityGapOptions options;
  options.com_shift_m = 0.2;
  EXPECT_FALSE(options.Valid(&why));
  EXPECT_NE(why.find("com_shift_m must be in [0, 0.05], got 0.2"), std::string::npos) << why;
  options = RealityGapOptions{};
  options.thermal_capacity_j_per_k = 0.0;
  EXPECT_FALSE(options.Valid(&why));
  EXPECT_NE(why.find("thermal_capacity_j_per_k must be in (0,"), std::string::npos) << why;
}

TEST(RealityGap, SameSeedGivesIdenticalTrialsAndDifferentSeedsDiffer) {
  auto run = [](std::uint64_t seed) {
    RealityGapOptions options;
    options.seed = seed;
    RealityGap gap(options);
    std::vector<TrialRecord> records;
    for (int trial = 0; trial < 3; ++trial) {
      Result<TrialRecord> record = gap.RunTrial(ModelParams{}, {kBound, 5.0, 100.0});
      EXPECT_TRUE(record.ok()) << record.message();
      records.push_back(*record);
    }
    return records;
  };
  const std::vector<TrialRecord> a = run(7), b = run(7), c = run(8);
  for (int trial = 0; trial < 3; ++trial) {
    EXPECT_EQ(a[trial].trace.z_m, b[trial].trace.z_m) << trial;
    EXPECT_EQ(a[trial].trace.x_m, b[trial].trace.x_m) << trial;
    EXPECT_EQ(a[trial].energy_j, b[trial].energy_j) << trial;
    EXPECT_NE(a[trial].trace.z_m, c[trial].trace.z_m) << trial;
    EXPECT_NE(a[trial].energy_j, c[trial].energy_j) << trial;
  }
  // Successive trials of one robot differ too.
  EXPECT_NE(a[0].trace.z_m, a[1].trace.z_m);
}

TEST(RealityGap, BatteryShiftStaysWithinOneCentimetreAndPitchesTheStandingRobot) {
  RealityGap gap(RealityGapOptions{});
  const ModelParams base;
  std::vector<double> shifts;
  for (int trial = 0; trial < 200; ++trial) shifts.push_back(gap.NextTrial(base).com_offset_x_m);
  for (double shift : shifts) EXPECT_LE(std::abs(shift), 0.01);
  EXPECT_NEAR(Sd(shifts), 0.01 / std::sqrt(3.0), 0.001);  // uniform on [-1 cm, 1 cm]
  // Standing on vertical legs, a battery moved forward loads the front legs more: the nose dips.
  for (const double shift : {-0.01, 0.01}) {
    TrialPerturbation perturbation = gap.NextTrial(base);
    perturbation.com_offset_x_m = shift;
    QrhexModel model(RealityGap::Apply(base, perturbation));
    BuehlerGait hold = kBound;
    hold.frequency_hz = 0.01, hold.duty = 0.99, hold.sweep_rad = 0.0, hold.offset_rad = 0.0;
    hold.leg_phase_rad = {0.0, 0.0, 0.0, 0.0};
    ASSERT_TRUE(model.Start({hold, 2.0, 100.0}).ok());
    model.Advance(2.0);
    EXPECT_LT(model.pitch_rad() * shift, 0.0) << "shift " << shift << " pitch " << model.pitch_rad();
    EXPECT_GT(std::abs(model.pitch_rad()), 1e-3);
  }
}

TEST(RealityGap, FrictionAndStartAnglesVaryPerTrialWithinTheirRanges) {
  RealityGap gap(RealityGapOptions{});
  const ModelParams base;
  std::vector<double> friction, jitter;
  for (int trial = 0; trial < 400; ++trial) {
    const TrialPerturbation p = gap.NextTrial(base);
    friction.push_back(p.friction_coefficient);
    EXPECT_GE(p.friction_coefficient, 0.85 * base.friction_coefficient);
    EXPECT_LE(p.friction_coefficient, 1.15 * base.friction_coefficient);
    for (double offset : p.start_offset_rad) jitter.push_back(offset);
  }
  EXPECT_NEAR(Sd(friction), 0.15 * base.friction_coefficient / std::sqrt(3.0), 0.01);
  EXPECT_NEAR(Sd(jitter), 0.05, 0.005);
  // The model starts the trial with its legs where the jitter put them (held by the PD against the
  // robot's weight, so compared with an unjittered start rather than with the clock).
  const std::array<double, kLegCount> offsets = {0.1, -0.1, 0.05, 0.0};
  QrhexModel jittered(base), straight(base);
  ASSERT_TRUE(jittered.Start({kBound, 1.0, 100.0}, offsets).ok());
  ASSERT_TRUE(straight.Start({kBound, 1.0, 100.0}).ok());
  for (int leg = 0; leg < kLegCount; ++leg)
    EXPECT_NEAR(jittered.joint_angle_rad(leg) - straight.joint_angle_rad(leg), offsets[leg], 0.02) << leg;
}

TEST(RealityGap, HeatingLowersTheTorqueLimitTrialAfterTrialAndRestCoolsIt) {
  RealityGap gap(RealityGapOptions{});
  const ModelParams base;
  double previous_torque = base.max_joint_torque_nm, previous_resistance = 0.0;
  for (int trial = 0; trial < 6; ++trial) {
    const TrialPerturbation p = gap.NextTrial(base);
    if (trial == 0) {
      EXPECT_EQ(p.max_joint_torque_nm, base.max_joint_torque_nm);  // cold motors
      EXPECT_EQ(p.winding_resistance_ohm, base.winding_resistance_ohm);
    } else {
      EXPECT_LT(p.max_joint_torque_nm, previous_torque) << trial;
      EXPECT_GT(p.winding_resistance_ohm, previous_resistance) << trial;
    }
    previous_torque = p.max_joint_torque_nm;
    previous_resistance = p.winding_resistance_ohm;
    gap.FinishTrial(SyntheticRecord(50.0, 30.0, 100.0), {kBound, 30.0, 100.0});
  }
  EXPECT_GT(gap.winding_temperature_rise_k(), 10.0);
  EXPECT_GE(previous_torque, RealityGapOptions{}.min_torque_fraction * base.max_joint_torque_nm);
  // An idle trial (no copper loss) lets the motors cool.
  const double hot = gap.winding_temperature_rise_k();
  gap.FinishTrial(SyntheticRecord(0.0, 30.0, 100.0), {kBound, 30.0, 100.0});
  EXPECT_LT(gap.winding_temperature_rise_k(), hot);
}

TEST(RealityGap, RealTrialsHeatTheMotorsOfOneRobot) {
  RealityGap gap(RealityGapOptions{});
  std::vector<double> limits;
  for (int trial = 0; trial < 3; ++trial) {
    limits.push_back(gap.NextTrial(ModelParams{}).max_joint_torque_nm);
    const Result<TrialRecord> record = gap.RunTrial(ModelParams{}, {kBound, 10.0, 100.0});
    ASSERT_TRUE(record.ok()) << record.message();
    EXPECT_GT(record->copper_loss_j, 0.0);
  }
  EXPECT_GT(gap.winding_temperature_rise_k(), 1.0);
  EXPECT_GT(limits[0], limits[1]);
  EXPECT_GT(limits[1], limits[2]);
}

TEST(RealityGap, MotionCaptureAddsMillimetreNoiseAt100HzReadAtTheStudyRate) {
  RealityGap gap(RealityGapOptions{});
  const TrialRecord truth = SyntheticRecord(0.0, 30.0, 100.0);
  const Trace capture = gap.FinishTrial(truth, {kBound, 30.0, 100.0});
  ASSERT_EQ(capture.t_s.size(), truth.trace.t_s.size());
  std::vector<double> z_error, x_error;
  for (std::size_t k = 0; k < capture.t_s.size(); ++k) {
    EXPECT_EQ(capture.t_s[k], truth.trace.t_s[k]);
    z_error.push_back(capture.z_m[k] - truth.trace.z_m[k]);
    x_error.push_back(capture.x_m[k] - truth.trace.x_m[k]);
  }
  EXPECT_NEAR(Sd(z_error), 0.001, 0.0001);
  EXPECT_NEAR(Sd(x_error), 0.001, 0.0001);
  // At 30 Hz each sample holds the latest 100 Hz frame: without noise, exactly that frame's value.
  RealityGapOptions quiet;
  quiet.mocap_noise_m = 0.0;
  RealityGap noiseless(quiet);
  const Trace slow = noiseless.FinishTrial(truth, {kBound, 30.0, 30.0});
  ASSERT_EQ(slow.t_s.size(), 900u);
  for (std::size_t k = 0; k < slow.t_s.size(); ++k) {
    EXPECT_EQ(slow.sample_rate_hz, 30.0);
    EXPECT_EQ(slow.x_m[k], truth.trace.x_m[static_cast<std::size_t>(std::floor(slow.t_s[k] * 100.0 + 1e-9))]);
  }
}

TEST(SimBody, RunsTheTrialsOfStudiesScoredFromTheSourceItReports) {
  TrialRequest request;
  request.height_source = "mocap";
  const SimBody capture(ModelParams{}, 0.0);
  const SimBody imu(ModelParams{}, 0.0, std::nullopt, SimImu{});
  EXPECT_TRUE(capture.CanRun(request).ok());
  EXPECT_NE(imu.CanRun(request).message().find("run gaitopt-sim without --imu-rate"), std::string::npos);
  request.height_source = "imu";
  EXPECT_TRUE(imu.CanRun(request).ok());
  EXPECT_NE(capture.CanRun(request).message().find("cost.height_source imu): run gaitopt-sim with --imu-rate"),
            std::string::npos);
}

TEST(SimBody, WithTheRealityGapTrialsAreSeededAndTheMotorsHeat) {
  auto run = [](std::uint64_t seed, std::vector<TrialOutcome>* outcomes) {
    RealityGapOptions options;
    options.seed = seed;
    SimBody body(ModelParams{}, 0.0, options);
    const std::atomic<bool> stop{false};
    for (int trial = 0; trial < 2; ++trial)
      outcomes->push_back(body.RunTrial({static_cast<std::uint64_t>(trial), kBound, 5.0, 50.0}, stop));
    return body.reality_gap()->winding_temperature_rise_k();
  };
  std::vector<TrialOutcome> a, b, c;
  const double heat = run(3, &a);
  run(3, &b);
  run(4, &c);
  EXPECT_GT(heat, 0.0);
  for (int trial = 0; trial < 2; ++trial) {
    ASSERT_EQ(a[trial].kind, OutcomeKind::kCompleted) << a[trial].reason;
    EXPECT_EQ(a[trial].trace.sample_rate_hz, 50.0);
    EXPECT_EQ(a[trial].trace.z_m.size(), 250u);
    EXPECT_EQ(a[trial].trace.z_m, b[trial].trace.z_m);
    EXPECT_EQ(a[trial].energy_j, b[trial].energy_j);
    EXPECT_NE(a[trial].trace.z_m, c[trial].trace.z_m);
  }
  // Without the gap the body is the plain model.
  SimBody plain(ModelParams{}, 0.0);
  EXPECT_EQ(plain.reality_gap(), nullptr);
  const std::atomic<bool> stop{false};
  const TrialOutcome outcome = plain.RunTrial({1, kBound, 5.0, 50.0}, stop);
  QrhexModel model{ModelParams{}};
  const Result<TrialRecord> record = model.Run({kBound, 5.0, 50.0});
  ASSERT_TRUE(record.ok());
  EXPECT_EQ(outcome.trace.z_m, record->trace.z_m);
  EXPECT_EQ(outcome.energy_j, record->energy_j);
}

}  // namespace
}  // namespace gaitopt::sim
