#include "sim-agent/sim_body.h"

#include <chrono>
#include <cmath>
#include <thread>

namespace gaitopt::sim {
namespace {

TrialOutcome Failed(const std::string& reason) {
  TrialOutcome outcome;
  outcome.kind = OutcomeKind::kFailed;
  outcome.reason = "simulator: " + reason;
  return outcome;
}

}  // namespace

SimBody::SimBody(const ModelParams& params, double pace, std::optional<RealityGapOptions> gap, std::optional<SimImu> imu)
    : params_(params), model_(params), pace_(pace), imu_(imu) {
  if (gap) gap_.emplace(*gap);
}

Status SimBody::CanRun(const TrialRequest& request) const {
  if (request.height_source == "imu" && !imu_)
    return Status::InvalidArgument("the study scores S from an IMU (cost.height_source imu): run gaitopt-sim with --imu-rate");
  if (request.height_source != "imu" && imu_)
    return Status::InvalidArgument("the study scores S from motion-capture heights (cost.height_source mocap): run "
                                   "gaitopt-sim without --imu-rate");
  return Status::Ok();
}

TrialOutcome SimBody::RunTrial(const TrialRequest& request, const std::atomic<bool>& stop) {
  TrialOutcome outcome;
  const TrialSpec spec{request.gait, request.duration_s, request.sample_rate_hz};
  // With an IMU the model records at its rate; the trace keeps every stride-th sample.
  TrialSpec recorded = gap_ ? gap_->CaptureSpec(spec) : spec;
  const double capture_rate_hz = recorded.sample_rate_hz;
  if (imu_) {
    if (Result<std::size_t> stride = CaptureStride(imu_->rate_hz, capture_rate_hz); !stride.ok())
      return Failed(stride.message());
    recorded.sample_rate_hz = imu_->rate_hz;
  }
  const std::uint64_t trial_index = trials_run_++;
  // With the reality gap, this trial's robot is a fresh perturbation of the model.
  std::optional<QrhexModel> perturbed;
  TrialPerturbation perturbation;
  QrhexModel* model = &model_;
  Status started = Status::Ok();
  if (gap_) {
    perturbation = gap_->NextTrial(params_);
    const ModelParams params = RealityGap::Apply(params_, perturbation);
    if (std::string why; !params.Valid(&why)) return Failed("reality gap: perturbed model: " + why);
    model = &perturbed.emplace(params);
    started = model->Start(recorded, perturbation.start_offset_rad);
  } else {
    started = model->Start(recorded);
  }
  if (!started.ok()) return Failed(started.message());
  // Integrate in slices so a stop request (and pacing) is honoured within a slice.
  constexpr double kSliceS = 0.05;
  const auto wall_start = std::chrono::steady_clock::now();
  while (!model->Done()) {
    if (stop.load()) {
      outcome.kind = OutcomeKind::kAborted;
      outcome.reason = "agent stopped at t = " + std::to_string(model->time_s()) + " s";
      return outcome;
    }
    const double reached = model->Advance(model->time_s() + kSliceS);
    if (pace_ > 0.0)
      std::this_thread::sleep_until(wall_start + std::chrono::duration<double>(reached / pace_));
  }
  Result<TrialRecord> record = model->Finish();
  if (!record.ok()) return Failed(record.message());
  outcome.kind = OutcomeKind::kCompleted;
  if (imu_) {
    Result<std::vector<ImuSample>> readings =
        SimulateImu(record->trace, record->pitch_rad, imu_->noise, imu_->seed + trial_index);
    if (!readings.ok()) return Failed(readings.message());
    Result<std::vector<double>> accel = VerticalAccelerations(*readings);
    if (!accel.ok()) return Failed(accel.message());
    outcome.height_source = "imu";
    outcome.imu.sample_rate_hz = imu_->rate_hz;
    outcome.imu.accel_z_mps2 = std::move(accel).value();
    for (const ImuSample& reading : *readings) outcome.imu.t_s.push_back(reading.t_s);
    Result<Trace> captured = CaptureOf(record->trace, capture_rate_hz);
    if (!captured.ok()) return Failed(captured.message());
    record->trace = std::move(captured).value();
  }
  outcome.trace = gap_ ? gap_->FinishTrial(*record, spec) : std::move(record->trace);
  if (imu_) outcome.trace.z_m.clear();  // no motion capture: the heights are not measured
  outcome.energy_j = record->energy_j;
  outcome.energy_source = "model-electrical";
  outcome.mass_kg = record->mass_kg;
  return outcome;
}

}  // namespace gaitopt::sim
