#include "gait/buehler_clock.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

namespace gaitopt {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

}  // namespace

bool BuehlerGait::Valid(std::string* why) const {
  if (!std::isfinite(frequency_hz) || frequency_hz <= 0.0 || frequency_hz > 20.0)
    return Fail(why, "frequency_hz must be in (0, 20], got " + std::to_string(frequency_hz));
  if (!std::isfinite(duty) || duty <= 0.0 || duty >= 1.0)
    return Fail(why, "duty must be in (0, 1), got " + std::to_string(duty));
  if (!std::isfinite(sweep_rad) || sweep_rad < 0.0 || sweep_rad >= kTwoPi)
    return Fail(why, "sweep_rad must be in [0, 2*pi), got " + std::to_string(sweep_rad));
  if (!std::isfinite(offset_rad) || offset_rad < -kTwoPi || offset_rad > kTwoPi)
    return Fail(why, "offset_rad must be in [-2*pi, 2*pi], got " + std::to_string(offset_rad));
  for (int leg = 0; leg < kLegCount; ++leg) {
    const double phase = leg_phase_rad[leg];
    if (!std::isfinite(phase) || phase < 0.0 || phase >= kTwoPi) {
      std::ostringstream message;
      message << "leg_phase_rad[" << leg << "] must be in [0, 2*pi), got " << phase;
      return Fail(why, message.str());
    }
  }
  return true;
}

BuehlerGait BoundGait(double frequency_hz, double duty, double sweep_rad, double offset_rad) {
  BuehlerGait gait;
  gait.frequency_hz = frequency_hz;
  gait.duty = duty;
  gait.sweep_rad = sweep_rad;
  gait.offset_rad = offset_rad;
  gait.leg_phase_rad = {0.0, 0.0, std::numbers::pi, std::numbers::pi};
  return gait;
}

BuehlerGait TrotGait(double frequency_hz, double duty, double sweep_rad, double offset_rad) {
  return PresetGait(GaitPreset::kTrot, frequency_hz, duty, sweep_rad, offset_rad);
}

BuehlerGait PronkGait(double frequency_hz, double duty, double sweep_rad, double offset_rad) {
  return PresetGait(GaitPreset::kPronk, frequency_hz, duty, sweep_rad, offset_rad);
}

const char* GaitPresetName(GaitPreset preset) {
  switch (preset) {
    case GaitPreset::kBound: return "bound";
    case GaitPreset::kTrot: return "trot";
    case GaitPreset::kPronk: return "pronk";
  }
  return "bound";
}

bool ParseGaitPreset(const std::string& name, GaitPreset* preset) {
  for (const GaitPreset candidate : {GaitPreset::kBound, GaitPreset::kTrot, GaitPreset::kPronk}) {
    if (name == GaitPresetName(candidate)) {
      *preset = candidate;
      return true;
    }
  }
  return false;
}

std::array<double, kLegCount> PresetLegPhases(GaitPreset preset) {
  constexpr double kPi = std::numbers::pi;
  switch (preset) {
    case GaitPreset::kBound: return {0.0, 0.0, kPi, kPi};  // front pair, then rear pair half a cycle later
    case GaitPreset::kTrot: return {0.0, kPi, kPi, 0.0};   // FL+RR, FR+RL
    case GaitPreset::kPronk: return {0.0, 0.0, 0.0, 0.0};
  }
  return {0.0, 0.0, kPi, kPi};
}

BuehlerGait PresetGait(GaitPreset preset, double frequency_hz, double duty, double sweep_rad, double offset_rad) {
  BuehlerGait gait;
  gait.frequency_hz = frequency_hz;
  gait.duty = duty;
  gait.sweep_rad = sweep_rad;
  gait.offset_rad = offset_rad;
  gait.leg_phase_rad = PresetLegPhases(preset);
  return gait;
}

BuehlerClock::BuehlerClock(const BuehlerGait& gait) : gait_(gait) {}

double BuehlerClock::LegAngle(int leg, double t_s) const {
  const double cycles = gait_.frequency_hz * t_s + gait_.leg_phase_rad[leg] / kTwoPi;
  const double whole = std::floor(cycles);
  const double s = cycles - whole;
  double within;
  if (s < gait_.duty) {
    within = (s / gait_.duty) * gait_.sweep_rad;
  } else {
    within = gait_.sweep_rad + ((s - gait_.duty) / (1.0 - gait_.duty)) * (kTwoPi - gait_.sweep_rad);
  }
  return gait_.offset_rad + kTwoPi * whole + within;
}

double BuehlerClock::LegVelocity(int leg, double t_s) const {
  const double cycles = gait_.frequency_hz * t_s + gait_.leg_phase_rad[leg] / kTwoPi;
  const double s = cycles - std::floor(cycles);
  if (s < gait_.duty) return gait_.frequency_hz * gait_.sweep_rad / gait_.duty;
  return gait_.frequency_hz * (kTwoPi - gait_.sweep_rad) / (1.0 - gait_.duty);
}

double PeakLegVelocity(const BuehlerGait& gait) {
  return std::max(gait.frequency_hz * gait.sweep_rad / gait.duty,
                  gait.frequency_hz * (kTwoPi - gait.sweep_rad) / (1.0 - gait.duty));
}

bool LegSpeedLimit::Valid(std::string* why) const {
  if (!std::isfinite(max_velocity_rad_s) || max_velocity_rad_s < 0.0 || max_velocity_rad_s > 10000.0)
    return Fail(why, "max_joint_velocity_rad_s must be in [0, 10000], got " + std::to_string(max_velocity_rad_s));
  if (!std::isfinite(torque_margin) || torque_margin < 0.0 || torque_margin >= 1.0)
    return Fail(why, "torque_margin must be in [0, 1), got " + std::to_string(torque_margin));
  return true;
}

double LegSpeedLimit::usable_rad_s() const {
  return announced() ? max_velocity_rad_s * (1.0 - torque_margin) : std::numeric_limits<double>::infinity();
}

bool LegSpeedLimit::Allows(const BuehlerGait& gait) const {
  return !announced() || PeakLegVelocity(gait) <= usable_rad_s();
}

}  // namespace gaitopt
