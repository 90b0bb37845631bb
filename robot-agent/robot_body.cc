#include "robot-agent/robot_body.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <thread>

#include "robot-agent/rate_loop.h"
#include "robot-agent/safety.h"
#include "robot-agent/trace_builder.h"
#include "robot-agent/trial_plan.h"

namespace gaitopt::robot {
namespace {

double UnixNow() {
  return 1e-9 * static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

// One trial from the first wait for feedback to the trace. Times t_s are seconds since the loop
// started (CLOCK_MONOTONIC); Unix time is unix0_ + t_s.
class TrialRun {
 public:
  TrialRun(const RobotConfig& config, MotorBus& motors, MocapSource* mocap, PowerSource* battery, ImuSource* imu,
           const TrialRequest& request, const std::atomic<bool>& stop)
      : config_(config), motors_(motors), mocap_(mocap), battery_(battery), imu_(imu), request_(request), stop_(stop),
        safety_(config.safety), loop_(config.control_rate_hz) {}

  TrialOutcome Execute();

 private:
  Status WaitForFeedback();
  void PollFeedback(double t_s, bool in_gait);
  std::optional<std::string> CheckSafety(double t_s, const LegAngles& setpoint);
  void BeginStop(double t_s, const std::string& reason, OutcomeKind kind);
  void MeasureStandingIfDue(double t_s, const TrialPlan& plan);
  void AnnounceMarksIfDue(double t_s, const TrialPlan& plan);
  TrialOutcome Finish(const TrialPlan& plan);
  TrialOutcome Fail(const std::string& reason) {
    TrialOutcome outcome;
    outcome.kind = OutcomeKind::kFailed;
    outcome.reason = reason;
    outcome.mass_kg = config_.mass_kg;
    return outcome;
  }

  const RobotConfig& config_;
  MotorBus& motors_;
  MocapSource* mocap_;    // null: no pose of the body (mocap.backend none); the IMU's attitude stands in
  PowerSource* battery_;  // null: no battery back end
  ImuSource* imu_;        // null: heights from motion capture
  const TrialRequest& request_;
  const std::atomic<bool>& stop_;
  SafetyMonitor safety_;
  RateLoop loop_;
  double unix0_ = 0.0;

  std::optional<JointSample> joints_;
  double last_joint_s_ = -1.0;
  std::vector<MocapSample> frames_;
  std::optional<MocapSample> last_valid_frame_;
  double last_valid_frame_s_ = -1.0;
  std::optional<std::string> pose_problem_;  // the first frame that broke a limit since the last tick
  std::optional<StandingReference> standing_;
  double energy_j_ = 0.0;
  bool have_effort_ = false;
  double last_effort_stamp_ = 0.0;
  std::vector<PowerSample> power_;  // the battery's readings over the trial
  std::vector<ImuReading> imu_readings_;  // the IMU's over the trial
  double last_imu_s_ = -1.0;              // when the newest reading arrived
  std::int64_t gait_feedback_ = 0;  // feedback polls during the gait ...
  std::int64_t late_feedback_ = 0;  // ... at which the newest joint state was older than trace.max_feedback_lag_s
  double worst_feedback_lag_s_ = 0.0;
  std::int64_t command_failures_ = 0;

  bool start_marked_ = false, end_marked_ = false;  // trace.speed_source operator: the marks announced
  std::optional<Ramp> stop_ramp_;
  std::string stop_reason_;
  OutcomeKind stop_kind_ = OutcomeKind::kFailed;
};

Status TrialRun::WaitForFeedback() {
  const double give_up_s = MonotonicNow() + config_.safety.startup_timeout_s;
  while (MonotonicNow() < give_up_s && !stop_.load()) {
    PollFeedback(0.0, false);
    if (joints_ && (mocap_ != nullptr ? last_valid_frame_.has_value() : last_imu_s_ >= 0.0)) return Status::Ok();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (stop_.load()) return Status::InvalidArgument("interrupted before the trial started");
  char text[300];
  const std::string feedback = mocap_ != nullptr ? mocap_->Describe() : imu_->Describe();
  std::snprintf(text, sizeof text, "no %s within safety.startup_timeout_s %g s (%s; %s)",
                !joints_ ? "joint state" : mocap_ != nullptr ? "tracked motion-capture frame" : "IMU reading",
                config_.safety.startup_timeout_s, motors_.Describe().c_str(), feedback.c_str());
  return Status::InvalidArgument(text);
}

void TrialRun::PollFeedback(double t_s, bool in_gait) {
  if (Result<std::vector<JointSample>> samples = motors_.Poll(); samples.ok()) {
    for (const JointSample& sample : *samples) {
      // Mechanical energy at the joints during the gait: the integral of sum |tau * omega|.
      if (in_gait && sample.has_effort && sample.has_velocity) {
        const double dt = have_effort_ ? sample.stamp_unix_s - last_effort_stamp_ : 0.0;
        double power_w = 0.0;
        for (int leg = 0; leg < kLegCount; ++leg) power_w += std::abs(sample.effort_nm[leg] * sample.velocity_rad_s[leg]);
        if (dt > 0.0 && dt < 0.1) energy_j_ += power_w * dt;
        have_effort_ = true;
        last_effort_stamp_ = sample.stamp_unix_s;
      }
      joints_ = sample;
      last_joint_s_ = t_s;
    }
  }
  if (in_gait && joints_) {
    // How old the newest joint state is at this tick: late delivery and missing states alike.
    const double age_s = joints_->stamp_unix_s != 0.0 ? unix0_ + t_s - joints_->stamp_unix_s : t_s - last_joint_s_;
    ++gait_feedback_;
    if (age_s > config_.trace.max_feedback_lag_s) ++late_feedback_;
    worst_feedback_lag_s_ = std::max(worst_feedback_lag_s_, age_s);
  }
  if (battery_ != nullptr)
    if (Result<std::vector<PowerSample>> readings = battery_->Poll(); readings.ok())
      power_.insert(power_.end(), readings->begin(), readings->end());
  if (imu_ != nullptr)
    if (Result<std::vector<ImuReading>> readings = imu_->Poll(); readings.ok() && !readings->empty()) {
      imu_readings_.insert(imu_readings_.end(), readings->begin(), readings->end());
      last_imu_s_ = t_s;
      // Without motion capture the IMU's attitude is what the pitch and roll limits judge.
      if (mocap_ == nullptr)
        for (const ImuReading& reading : *readings)
          if (!pose_problem_) pose_problem_ = safety_.CheckAttitude(AttitudeOf(reading));
    }
  if (mocap_ == nullptr) return;
  Result<std::vector<MocapSample>> frames = mocap_->Poll(unix0_ + t_s);
  if (!frames.ok()) return;
  for (const MocapSample& frame : *frames) {
    frames_.push_back(frame);
    if (!frame.valid) continue;
    last_valid_frame_ = frame;
    last_valid_frame_s_ = t_s;
    if (!pose_problem_) pose_problem_ = safety_.CheckPose(frame);
  }
}

std::optional<std::string> TrialRun::CheckSafety(double t_s, const LegAngles& setpoint) {
  if (pose_problem_) return pose_problem_;
  if (auto lost = mocap_ != nullptr ? safety_.CheckMocapFresh(t_s, last_valid_frame_s_) : safety_.CheckImuFresh(t_s, last_imu_s_))
    return lost;
  if (auto lost = safety_.CheckJointsFresh(t_s, last_joint_s_)) return lost;
  return safety_.CheckFollowing(t_s, setpoint, joints_->position_rad);
}

void TrialRun::BeginStop(double t_s, const std::string& reason, OutcomeKind kind) {
  stop_reason_ = reason;
  stop_kind_ = kind;
  const LegAngles from = joints_->position_rad;
  stop_ramp_ = Ramp{from, NearestStand(config_.stand.angles_rad, from), t_s, config_.stand.ramp_s};
  spdlog::warn("trial {}: stopping ({}): ramping to the stand", request_.trial_id, reason);
}

void TrialRun::MeasureStandingIfDue(double t_s, const TrialPlan& plan) {
  if (standing_ || t_s < plan.gait_start_s() - config_.stand.ramp_s) return;
  // The second half of the settle time: the body has stopped moving after the approach.
  const double to_s = plan.gait_start_s() - config_.stand.ramp_s;
  const double from_s = to_s - config_.stand.settle_s / 2.0;
  if (mocap_ == nullptr) {
    Result<Attitude> attitude = MeanAttitude(imu_readings_, unix0_ + from_s, unix0_ + to_s);
    if (!attitude.ok()) return BeginStop(t_s, attitude.message(), OutcomeKind::kFailed);
    standing_ = StandingReference{};
    standing_->attitude = *attitude;
    safety_.SetStandingAttitude(*attitude);
    spdlog::info("trial {}: standing (IMU) at pitch {:.3f} rad, roll {:.3f} rad", request_.trial_id,
                 attitude->pitch_rad, attitude->roll_rad);
    return;
  }
  Result<StandingReference> standing =
      MeasureStanding(frames_, unix0_ + from_s, unix0_ + to_s, config_.stand.height_m);
  if (!standing.ok()) return BeginStop(t_s, standing.message(), OutcomeKind::kFailed);
  standing_ = *standing;
  safety_.SetStandingAttitude(standing_->attitude);
  spdlog::info("trial {}: standing at ground z {:.4f} m from {} frames, pitch {:.3f} rad, roll {:.3f} rad",
               request_.trial_id, standing_->ground_z_m, standing_->frames, standing_->attitude.pitch_rad,
               standing_->attitude.roll_rad);
}

void TrialRun::AnnounceMarksIfDue(double t_s, const TrialPlan& plan) {
  if (!config_.trace.operator_speed) return;
  if (!start_marked_ && t_s >= plan.gait_start_s() + request_.settle_s) {
    start_marked_ = true;
    spdlog::warn("trial {}: MARK the floor under the body centre now: the start of the measured distance "
                 "({:.3g} s into the gait)", request_.trial_id, request_.settle_s);
  }
  if (!end_marked_ && t_s >= plan.gait_start_s() + request_.duration_s) {
    end_marked_ = true;
    spdlog::warn("trial {}: MARK the floor under the body centre now: the end of the measured distance",
                 request_.trial_id);
  }
}

TrialOutcome TrialRun::Execute() {
  if (mocap_ != nullptr) mocap_->Restart(UnixNow());
  unix0_ = UnixNow();
  if (Status ready = WaitForFeedback(); !ready.ok()) {
    TrialOutcome outcome = Fail(ready.message());
    if (stop_.load()) outcome.kind = OutcomeKind::kAborted;
    return outcome;
  }
  if (mocap_ != nullptr)
    if (auto outside = safety_.CheckPose(*last_valid_frame_)) return Fail("not started: " + *outside);
  const TrialPlan plan(request_.gait, request_.duration_s, config_.stand, joints_->position_rad);
  if (Status fast = plan.CheckVelocity(config_.motors.joints); !fast.ok()) return Fail("not started: " + fast.message());

  loop_.Start();
  unix0_ = UnixNow();
  last_joint_s_ = last_valid_frame_s_ = 0.0;  // fresh as of now: they just arrived
  if (last_imu_s_ >= 0.0) last_imu_s_ = 0.0;
  for (;;) {
    const double t_s = loop_.WaitNext();
    const TrialPhase phase = plan.PhaseAt(t_s);
    PollFeedback(t_s, phase == TrialPhase::kGait);
    LegAngles setpoint;
    if (stop_ramp_) {
      if (t_s >= stop_ramp_->start_s + stop_ramp_->duration_s) break;
      setpoint = stop_ramp_->At(t_s);
    } else {
      if (phase == TrialPhase::kDone) break;
      MeasureStandingIfDue(t_s, plan);
      AnnounceMarksIfDue(t_s, plan);
      setpoint = plan.SetpointAt(t_s);
      if (stop_.load()) BeginStop(t_s, "interrupted (SIGINT/SIGTERM)", OutcomeKind::kAborted);
      else if (auto reason = stop_ramp_ ? std::nullopt : CheckSafety(t_s, setpoint))
        BeginStop(t_s, "safety stop in " + std::string(TrialPhaseName(phase)) + ": " + *reason, OutcomeKind::kFailed);
      if (stop_ramp_) setpoint = stop_ramp_->At(t_s);
    }
    if (Status sent = motors_.Command(setpoint); !sent.ok() && command_failures_++ == 0)
      spdlog::warn("trial {}: set-point not sent: {}", request_.trial_id, sent.message());
  }
  return Finish(plan);
}

TrialOutcome TrialRun::Finish(const TrialPlan& plan) {
  const LoopTiming& timing = loop_.timing();
  spdlog::info("trial {}: control loop at {:.0f} Hz: {} ticks, wake-up lateness mean {:.1f} us, rms {:.1f} us, "
               "max {:.1f} us, {} overruns, {} set-points not sent",
               request_.trial_id, config_.control_rate_hz, timing.ticks, 1e6 * timing.mean_lateness_s,
               1e6 * timing.rms_lateness_s, 1e6 * timing.max_lateness_s, timing.overruns, command_failures_);
  TrialOutcome outcome = Fail("");
  outcome.timing_jitter_s = timing.rms_lateness_s;
  if (gait_feedback_ > 0) {
    outcome.late_feedback_fraction = static_cast<double>(late_feedback_) / static_cast<double>(gait_feedback_);
    const auto log = *outcome.late_feedback_fraction > 0.05 ? spdlog::level::warn : spdlog::level::info;
    spdlog::log(log, "trial {}: at {} of {} control ticks the newest joint state was more than {} s old (worst {:.1f} ms)",
                request_.trial_id, late_feedback_, gait_feedback_, config_.trace.max_feedback_lag_s,
                1e3 * worst_feedback_lag_s_);
  }
  if (stop_ramp_) {
    outcome.kind = stop_kind_;
    outcome.reason = stop_reason_;
    return outcome;
  }
  const double gait_start_unix_s = unix0_ + plan.gait_start_s();
  spdlog::info("trial {}: gait started at {:.6f} (Unix s)", request_.trial_id, gait_start_unix_s);
  const TraceWindow window{gait_start_unix_s, request_.duration_s, request_.sample_rate_hz, config_.trace.max_gap_s};
  // Without motion capture the trace is the trial's clock alone: no heights, no track.
  Result<Trace> trace = mocap_ != nullptr ? BuildTrace(frames_, *standing_, window) : ClockOnlyTrace(window);
  if (!trace.ok()) {
    outcome.reason = trace.message();
    return outcome;
  }
  if (request_.height_source == "imu") {
    Result<ImuTrace> imu = BuildImuTrace(imu_readings_, {gait_start_unix_s, request_.duration_s, config_.imu.rate_hz,
                                                         config_.imu.max_gap_s, config_.imu.lever_arm_m});
    if (!imu.ok()) {
      outcome.reason = imu.message();
      return outcome;
    }
    trace->z_m.clear();  // the IMU's acceleration stands for the heights
    outcome.height_source = "imu";
    outcome.imu = std::move(imu).value();
  }
  outcome.kind = OutcomeKind::kCompleted;
  outcome.trace = std::move(trace).value();
  // The operator's distance, when asked for, replaces it after the trial (OperatorBody).
  outcome.speed_source = config_.mocap.backend == MocapBackend::kRos2Odometry ? "odometry" : "mocap";
  if (battery_ != nullptr) {
    Result<double> drawn = BatteryEnergy(power_, gait_start_unix_s, gait_start_unix_s + request_.duration_s,
                                         config_.energy.max_gap_s);
    if (drawn.ok()) {
      outcome.energy_j = *drawn;
      outcome.energy_source = "battery";
      return outcome;
    }
    spdlog::warn("trial {}: no battery energy ({}){}", request_.trial_id, drawn.message(),
                 have_effort_ ? "; reporting the joints' mechanical energy" : "");
  }
  if (have_effort_) {
    outcome.energy_j = energy_j_;
    outcome.energy_source = "joint-mechanical";
  }
  return outcome;
}

}  // namespace

Status RobotBody::CanRun(const TrialRequest& request) const {
  if (request.height_source == "imu" && imu_ == nullptr)
    return Status::InvalidArgument("the study scores S from an IMU (cost.height_source imu), and this robot has none "
                                   "(imu.backend none in its config)");
  if (request.height_source != "imu" && mocap_ == nullptr)
    return Status::InvalidArgument("the study scores S from motion-capture heights (cost.height_source mocap), and this "
                                   "robot has no motion capture (mocap.backend none in its config)");
  return Status::Ok();
}

TrialOutcome RobotBody::RunTrial(const TrialRequest& request, const std::atomic<bool>& stop) {
  TrialRun run(config_, *motors_, mocap_, battery_, imu_, request, stop);
  TrialOutcome outcome = run.Execute();
  if (outcome.kind != OutcomeKind::kCompleted)
    spdlog::warn("trial {} {}: {}", request.trial_id, outcome.kind == OutcomeKind::kAborted ? "aborted" : "failed",
                 outcome.reason);
  return outcome;
}

}  // namespace gaitopt::robot
