#include "sim-agent/sim_body.h"

#include <chrono>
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

SimBody::SimBody(const ModelParams& params, double pace, std::optional<RealityGapOptions> gap)
    : params_(params), model_(params), pace_(pace) {
  if (gap) gap_.emplace(*gap);
}

TrialOutcome SimBody::RunTrial(const TrialRequest& request, const std::atomic<bool>& stop) {
  TrialOutcome outcome;
  const TrialSpec spec{request.gait, request.duration_s, request.sample_rate_hz};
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
    started = model->Start(gap_->CaptureSpec(spec), perturbation.start_offset_rad);
  } else {
    started = model->Start(spec);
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
  outcome.trace = gap_ ? gap_->FinishTrial(*record, spec) : std::move(record->trace);
  outcome.energy_j = record->energy_j;
  outcome.energy_source = "model-electrical";
  outcome.mass_kg = record->mass_kg;
  return outcome;
}

}  // namespace gaitopt::sim
