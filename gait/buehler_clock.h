// The Buehler clock (paper §II-C): the leg-angle reference every RHex-style gait follows.
// Each leg sweeps slowly through phi_s radians during a fraction delta of the cycle (stance) and
// recirculates quickly through the remaining 2*pi - phi_s. Angles are unwrapped: they grow by 2*pi per
// cycle, so the reference is continuous and monotonic in time, not only modulo 2*pi.
#pragma once

#include <array>
#include <string>

namespace gaitopt {

inline constexpr int kLegCount = 4;
// Leg order everywhere: front-left, front-right, rear-left, rear-right.
inline constexpr std::array<const char*, kLegCount> kLegNames = {"front_left", "front_right", "rear_left",
                                                                  "rear_right"};

struct BuehlerGait {
  double frequency_hz = 3.4;  // driving frequency f (cycles per second)
  double duty = 0.5;          // delta in (0, 1): fraction of the cycle spent in the slow sweep
  double sweep_rad = 1.0;     // phi_s in [0, 2*pi): angle covered by the slow sweep
  double offset_rad = 0.0;    // phi_0: leg angle where the slow sweep starts (0 = leg straight down)
  std::array<double, kLegCount> leg_phase_rad = {0.0, 0.0, 3.14159265358979, 3.14159265358979};

  // True when every field is in range; otherwise *why names the field and the allowed range.
  bool Valid(std::string* why) const;
};

// The paper's bound: front legs in phase, rear legs pi behind them.
BuehlerGait BoundGait(double frequency_hz, double duty, double sweep_rad, double offset_rad);
// A trot: diagonal pairs in phase (front-left with rear-right, front-right with rear-left), the two
// pairs pi apart.
BuehlerGait TrotGait(double frequency_hz, double duty, double sweep_rad, double offset_rad);
// A pronk: all four legs in phase.
BuehlerGait PronkGait(double frequency_hz, double duty, double sweep_rad, double offset_rad);

// The named presets, for command lines and config files.
enum class GaitPreset { kBound, kTrot, kPronk };
// "bound" / "trot" / "pronk".
const char* GaitPresetName(GaitPreset preset);
// The preset of that name; false (and *preset untouched) for any other name.
bool ParseGaitPreset(const std::string& name, GaitPreset* preset);
// The leg phase offsets (rad, leg order of kLegNames) of a preset.
std::array<double, kLegCount> PresetLegPhases(GaitPreset preset);
// A gait of the preset's leg phases with the given clock values.
BuehlerGait PresetGait(GaitPreset preset, double frequency_hz, double duty, double sweep_rad, double offset_rad);

// The fastest a leg turns under the gait's clock, rad/s: the slow sweep's f * sweep / duty or the fast
// return's f * (2 pi - sweep) / (1 - duty), whichever is larger. Requires gait.Valid().
double PeakLegVelocity(const BuehlerGait& gait);

// The leg-speed limit an agent announces for the gaits it is given (AgentStatus): 0 max_velocity_rad_s
// announces none (simulation). A gait is within it when its PeakLegVelocity is at most
// max_velocity_rad_s * (1 - torque_margin): on a DC motor, whose torque falls linearly to 0 at its top
// speed, the margin is the fraction of stall torque still available at the gait's peak speed.
struct LegSpeedLimit {
  double max_velocity_rad_s = 0.0;  // the slowest joint's max_velocity_rad_s; 0: no limit
  double torque_margin = 0.0;       // [0, 1)
  bool announced() const { return max_velocity_rad_s > 0.0; }
  // True when max_velocity_rad_s is in [0, 10000] and torque_margin in [0, 1); otherwise *why says which.
  bool Valid(std::string* why) const;
  // max_velocity_rad_s * (1 - torque_margin); +infinity without a limit.
  double usable_rad_s() const;
  // True without a limit, or when the gait's peak leg speed is within the usable speed.
  bool Allows(const BuehlerGait& gait) const;
};

class BuehlerClock {
 public:
  // Requires gait.Valid().
  explicit BuehlerClock(const BuehlerGait& gait);

  // Unwrapped reference angle of leg `leg` (0..3) at time t_s >= 0, radians, forward rotation positive.
  double LegAngle(int leg, double t_s) const;
  // Its time derivative, rad/s (piecewise constant).
  double LegVelocity(int leg, double t_s) const;
  const BuehlerGait& gait() const { return gait_; }

 private:
  BuehlerGait gait_;
};

}  // namespace gaitopt
