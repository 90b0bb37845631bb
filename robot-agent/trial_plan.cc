#include "robot-agent/trial_plan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace gaitopt::robot {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Minimum-jerk profile s(u) = 10u^3 - 15u^4 + 6u^5 on u in [0, 1].
double MinimumJerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

}  // namespace

LegAngles Ramp::At(double t_s) const {
  const double s = MinimumJerk((t_s - start_s) / duration_s);
  LegAngles angles;
  for (int leg = 0; leg < kLegCount; ++leg) angles[leg] = from[leg] + s * (to[leg] - from[leg]);
  return angles;
}

double Ramp::PeakVelocity(int leg) const { return 1.875 * std::abs(to[leg] - from[leg]) / duration_s; }

double NearestEquivalent(double target_rad, double near_rad) {
  return target_rad + kTwoPi * std::round((near_rad - target_rad) / kTwoPi);
}

LegAngles NearestStand(const LegAngles& stand_rad, const LegAngles& near_rad) {
  LegAngles nearest;
  for (int leg = 0; leg < kLegCount; ++leg) nearest[leg] = NearestEquivalent(stand_rad[leg], near_rad[leg]);
  return nearest;
}

const char* TrialPhaseName(TrialPhase phase) {
  switch (phase) {
    case TrialPhase::kApproach: return "approach";
    case TrialPhase::kSettle: return "settle";
    case TrialPhase::kRampToStart: return "ramp to start";
    case TrialPhase::kGait: return "gait";
    case TrialPhase::kReturn: return "return";
    case TrialPhase::kDone: return "done";
  }
  return "done";
}

TrialPlan::TrialPlan(const BuehlerGait& gait, double duration_s, const StandConfig& stand, const LegAngles& from_rad)
    : clock_(gait), duration_s_(duration_s) {
  const LegAngles stand_rad = NearestStand(stand.angles_rad, from_rad);
  approach_ = {from_rad, stand_rad, 0.0, stand.ramp_s};
  LegAngles start_rad;
  for (int leg = 0; leg < kLegCount; ++leg) {
    const double clock_start = clock_.LegAngle(leg, 0.0);
    start_rad[leg] = NearestEquivalent(clock_start, stand_rad[leg]);
    turns_rad_[leg] = start_rad[leg] - clock_start;
  }
  to_start_ = {stand_rad, start_rad, settle_start_s() + stand.settle_s, stand.ramp_s};
  LegAngles end_rad;
  for (int leg = 0; leg < kLegCount; ++leg) end_rad[leg] = clock_.LegAngle(leg, duration_s_) + turns_rad_[leg];
  back_ = {end_rad, NearestStand(stand.angles_rad, end_rad), gait_end_s(), stand.ramp_s};
}

TrialPhase TrialPlan::PhaseAt(double t_s) const {
  if (t_s < settle_start_s()) return TrialPhase::kApproach;
  if (t_s < to_start_.start_s) return TrialPhase::kSettle;
  if (t_s < gait_start_s()) return TrialPhase::kRampToStart;
  if (t_s < gait_end_s()) return TrialPhase::kGait;
  if (t_s < end_s()) return TrialPhase::kReturn;
  return TrialPhase::kDone;
}

LegAngles TrialPlan::SetpointAt(double t_s) const {
  switch (PhaseAt(t_s)) {
    case TrialPhase::kApproach: return approach_.At(t_s);
    case TrialPhase::kSettle: return approach_.to;
    case TrialPhase::kRampToStart: return to_start_.At(t_s);
    case TrialPhase::kGait: {
      LegAngles angles;
      for (int leg = 0; leg < kLegCount; ++leg)
        angles[leg] = clock_.LegAngle(leg, t_s - gait_start_s()) + turns_rad_[leg];
      return angles;
    }
    case TrialPhase::kReturn: return back_.At(t_s);
    case TrialPhase::kDone: return back_.to;
  }
  return back_.to;
}

Status TrialPlan::CheckVelocity(const std::array<JointConfig, kLegCount>& joints) const {
  const double clock = PeakLegVelocity(clock_.gait());
  for (int leg = 0; leg < kLegCount; ++leg) {
    const double needed = std::max({clock, approach_.PeakVelocity(leg), to_start_.PeakVelocity(leg),
                                    back_.PeakVelocity(leg)});
    if (needed > joints[leg].max_velocity_rad_s) {
      char text[240];
      std::snprintf(text, sizeof text, "the trial needs %.3g rad/s on joint %s, above its max_velocity_rad_s %.3g",
                    needed, joints[leg].name.c_str(), joints[leg].max_velocity_rad_s);
      return Status::InvalidArgument(text);
    }
  }
  return Status::Ok();
}

}  // namespace gaitopt::robot
