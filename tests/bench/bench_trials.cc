#include "tests/bench/bench_trials.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <thread>

#include "gait/cost.h"

namespace gaitopt::bench {

namespace {

// RealityGap::RunTrial with the model recorded at imu.rate_hz: the capture is made from the samples at the
// capture rate's instants (the model's steps do not depend on its recording rate), and *imu_cost is the
// trial's cost with S from its simulated IMU (nullopt if that cannot be scored).
Result<sim::TrialRecord> RunImuTrial(const gaitopt::StudyConfig& config, const sim::TrialSpec& spec,
                                     const sim::ModelParams& base, sim::RealityGap& gap, const ImuScoring& imu,
                                     std::uint64_t imu_seed, std::optional<double>* imu_cost) {
  const sim::TrialPerturbation perturbation = gap.NextTrial(base);
  const sim::ModelParams params = sim::RealityGap::Apply(base, perturbation);
  if (std::string why; !params.Valid(&why)) return Status::InvalidArgument("reality gap: perturbed model: " + why);
  const sim::TrialSpec capture = gap.CaptureSpec(spec);
  if (Result<std::size_t> stride = sim::CaptureStride(imu.rate_hz, capture.sample_rate_hz); !stride.ok())
    return stride.status();
  sim::TrialSpec fine = capture;
  fine.sample_rate_hz = imu.rate_hz;
  sim::QrhexModel model(params);
  if (Status started = model.Start(fine, perturbation.start_offset_rad); !started.ok()) return started;
  model.Advance(spec.duration_s);
  Result<sim::TrialRecord> record = model.Finish();
  if (!record.ok()) return record;
  const Trace centre = record->trace;  // the true centre at the IMU's rate
  Result<Trace> coarse = sim::CaptureOf(centre, capture.sample_rate_hz);
  if (!coarse.ok()) return coarse.status();
  record->trace = std::move(coarse).value();
  record->trace = gap.FinishTrial(*record, spec);

  Result<std::vector<sim::ImuSample>> readings = sim::SimulateImu(centre, record->pitch_rad, imu.noise, imu_seed, imu.mount);
  if (!readings.ok()) return record;
  Result<std::vector<double>> accel =
      sim::VerticalAccelerations(*readings, imu.lever_arm ? sim::LeverArmToCentre(imu.mount) : Vector3{});
  Result<GaitMetrics> captured = ScoreTrace(record->trace, spec.gait.frequency_hz, config.cost);
  if (!accel.ok() || !captured.ok()) return record;
  std::vector<double> t_s;
  t_s.reserve(readings->size());
  for (const sim::ImuSample& reading : *readings) t_s.push_back(reading.t_s);
  Result<double> score = HarmonicScoreOfAcceleration(t_s, *accel, imu.rate_hz, spec.gait.frequency_hz, config.cost);
  if (!score.ok()) return record;
  *imu_cost = -((1.0 - config.cost.alpha) * captured->speed_mps + config.cost.alpha * *score);
  return record;
}

}  // namespace

Trial RunTrial(const gaitopt::StudyConfig& config, const gaitopt::Point& point, const sim::ModelParams& params,
               sim::RealityGap* gap, const ImuScoring* imu, std::uint64_t imu_seed) {
  const sim::TrialSpec spec{config.GaitAt(point), config.trial.duration_s, config.trial.sample_rate_hz};
  Trial trial{point, std::nullopt, std::nullopt, std::nullopt};
  Result<sim::TrialRecord> record = gap && imu ? RunImuTrial(config, spec, params, *gap, *imu, imu_seed, &trial.imu_cost)
                                    : gap      ? gap->RunTrial(params, spec)
                                               : sim::QrhexModel(params).Run(spec);
  if (!record.ok()) return trial;
  Result<GaitMetrics> metrics = ScoreTrace(record->trace, spec.gait.frequency_hz, config.cost);
  if (!metrics.ok() || (imu && gap && !trial.imu_cost)) {
    trial.imu_cost.reset();
    return trial;
  }
  trial.cost = metrics->cost;
  trial.specific_resistance = SpecificResistance(record->energy_j, record->mass_kg, DistanceTravelled(record->trace));
  return trial;
}

std::vector<Trial> RunSession(const gaitopt::StudyConfig& config, const std::vector<gaitopt::Point>& gaits,
                              const sim::ModelParams& physical, sim::RealityGapOptions gap, std::uint64_t robot_seed) {
  gap.seed = robot_seed;
  sim::RealityGap robot(gap);
  std::vector<Trial> trials;
  trials.reserve(gaits.size());
  for (const gaitopt::Point& gait : gaits) trials.push_back(RunTrial(config, gait, physical, &robot));
  return trials;
}

std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  server::SplitMix64 mix(seed * 0x9e3779b97f4a7c15ULL ^ (stream << 40) ^ index);
  mix.Next();
  return mix.Next();
}

std::uint64_t OptimizerSeed(std::uint64_t seed, const std::string& method, int epoch) {
  std::uint64_t name_hash = 0xcbf29ce484222325ULL;  // FNV-1a of the method's name
  for (unsigned char c : method) name_hash = (name_hash ^ c) * 0x100000001b3ULL;
  const std::uint64_t per_method = DeriveSeed(seed, kOptimizer, name_hash);
  return DeriveSeed(per_method, kOptimizer, static_cast<std::uint64_t>(epoch)) >> 11;
}

std::optional<double> MeanSpecificResistance(const std::vector<Trial>& trials) {
  double sum = 0.0;
  int count = 0;
  for (const Trial& trial : trials)
    if (trial.specific_resistance) sum += *trial.specific_resistance, ++count;
  return count == 0 ? std::nullopt : std::optional<double>(sum / count);
}

nlohmann::ordered_json RealityGapJson(const sim::RealityGapOptions& gap) {
  return {{"com_shift_m", gap.com_shift_m},
          {"friction_variation", gap.friction_variation},
          {"leg_angle_jitter_rad", gap.leg_angle_jitter_rad},
          {"mocap_noise_m", gap.mocap_noise_m},
          {"mocap_rate_hz", gap.mocap_rate_hz},
          {"thermal_capacity_j_per_k", gap.thermal_capacity_j_per_k},
          {"thermal_resistance_k_per_w", gap.thermal_resistance_k_per_w},
          {"rest_between_trials_s", gap.rest_between_trials_s},
          {"torque_derating_per_k", gap.torque_derating_per_k},
          {"min_torque_fraction", gap.min_torque_fraction}};
}

void ParallelFor(int count, int jobs, const std::string& label, const std::function<void(int)>& task) {
  std::atomic<int> next{0}, done{0};
  std::mutex print;
  const auto start = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (int i = next++; i < count; i = next++) {
      task(i);
      const int finished = ++done;
      if (finished % std::max(1, count / 50) != 0 && finished != count) continue;
      std::lock_guard<std::mutex> lock(print);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "\rcompare: %s %d/%d (%.0f s)", label.c_str(), finished, count, seconds);
      if (finished == count) std::fprintf(stderr, "\n");
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < std::max(1, std::min(jobs, count)); ++j) threads.emplace_back(worker);
  for (std::thread& thread : threads) thread.join();
}

}  // namespace gaitopt::bench
