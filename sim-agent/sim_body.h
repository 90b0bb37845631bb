// The Body a simulation agent runs trials on: the planar QRHex model, optionally paced against the wall
// clock so that a simulated trial takes as long as a real one would (for tests of leases and restarts,
// and for the hardware emulator), and optionally with the reality gap (sim-agent/reality_gap.h): each
// trial then runs a freshly perturbed robot, the motors' heating carries over from trial to trial, and
// the trace is what a 100 Hz motion-capture system would have seen. With an IMU (SimImu), a trial is
// reported as a robot without motion capture reports it: the planar track (for the speed) with no
// heights, and the vertical acceleration of a simulated on-board IMU (sim-agent/imu_model.h) at its rate,
// height_source "imu".
#pragma once

#include <optional>

#include "agent/body.h"
#include "sim-agent/imu_model.h"
#include "sim-agent/qrhex_model.h"
#include "sim-agent/reality_gap.h"

namespace gaitopt::sim {

// The IMU of a simulated robot that reports its trials from it.
struct SimImu {
  double rate_hz = 500.0;  // a whole multiple of the trials' sample rate (and of the capture rate)
  ImuNoise noise;
  std::uint64_t seed = 1;  // trial k of the agent draws its noise from seed + k
};

class SimBody : public agent::Body {
 public:
  // pace: simulated seconds per wall-clock second; 0 runs as fast as the machine can.
  // Requires params.Valid(), pace >= 0 and, when given, gap->Valid() and imu->noise.Valid().
  SimBody(const ModelParams& params, double pace, std::optional<RealityGapOptions> gap = std::nullopt,
          std::optional<SimImu> imu = std::nullopt);
  TrialOutcome RunTrial(const TrialRequest& request, const std::atomic<bool>& stop) override;
  // With an IMU it reports IMU trials only, and without one motion-capture trials only: the study's
  // cost.height_source must be the one it reports.
  Status CanRun(const TrialRequest& request) const override;

  // The reality gap's state (its motors' temperature), or null without one.
  const RealityGap* reality_gap() const { return gap_ ? &*gap_ : nullptr; }

 private:
  ModelParams params_;
  QrhexModel model_;
  double pace_;
  std::optional<RealityGap> gap_;
  std::optional<SimImu> imu_;
  std::uint64_t trials_run_ = 0;
};

}  // namespace gaitopt::sim
