#include "tests/bench/compare_options.h"

namespace gaitopt::bench {
namespace {

void AddGapOptions(CLI::App& app, sim::RealityGapOptions& gap) {
  app.add_option("--gap-com-shift", gap.com_shift_m, "reality gap: half-width of the uniform battery shift per trial, m")
      ->default_val(gap.com_shift_m);
  app.add_option("--gap-friction-variation", gap.friction_variation,
                 "reality gap: friction drawn as the model's times uniform [1 - x, 1 + x] per trial")
      ->default_val(gap.friction_variation);
  app.add_option("--gap-leg-jitter", gap.leg_angle_jitter_rad, "reality gap: sd of each leg's start angle, rad")
      ->default_val(gap.leg_angle_jitter_rad);
  app.add_option("--gap-mocap-noise", gap.mocap_noise_m, "reality gap: sd of each motion-capture frame's x and z, m")
      ->default_val(gap.mocap_noise_m);
  app.add_option("--gap-mocap-rate", gap.mocap_rate_hz, "reality gap: motion-capture rate, Hz")->default_val(gap.mocap_rate_hz);
  app.add_option("--gap-thermal-capacity", gap.thermal_capacity_j_per_k, "reality gap: motor heat capacity, J/K")
      ->default_val(gap.thermal_capacity_j_per_k);
  app.add_option("--gap-thermal-resistance", gap.thermal_resistance_k_per_w, "reality gap: winding to ambient, K/W")
      ->default_val(gap.thermal_resistance_k_per_w);
  app.add_option("--gap-rest", gap.rest_between_trials_s, "reality gap: cooling time between trials, s")
      ->default_val(gap.rest_between_trials_s);
  app.add_option("--gap-torque-derating", gap.torque_derating_per_k,
                 "reality gap: torque-limit fraction lost per kelvin of winding temperature rise (0: no heating effect)")
      ->default_val(gap.torque_derating_per_k);
  app.add_option("--gap-min-torque-fraction", gap.min_torque_fraction, "reality gap: floor of the torque derating")
      ->default_val(gap.min_torque_fraction);
}

void AddReferenceOptions(CLI::App& app, Settings& settings) {
  ReferenceOptions& reference = settings.reference;
  app.add_option("--reference-screen", reference.screen_trials, "reference: screening trials per grid arm")
      ->default_val(reference.screen_trials)
      ->check(CLI::Range(1, 100));
  app.add_option("--reference-best", reference.best, "reference: arms with the lowest screening means re-measured")
      ->default_val(reference.best)
      ->check(CLI::Range(1, 1000));
  app.add_option("--reference-trials", reference.remeasure_trials, "reference: fresh trials per re-measured arm")
      ->default_val(reference.remeasure_trials)
      ->check(CLI::Range(2, 10000));
  app.add_option("--reference-cache", settings.reference_cache,
                 "JSON file keeping references by model, study, seed, --gap-* and --reference-* (read, else estimated "
                 "and added)");
}

}  // namespace

void AddOptions(CLI::App& app, Settings& settings) {
  app.add_option("--epochs", settings.epochs, "paired epochs per method")->default_val(settings.epochs)->check(CLI::Range(1, 1000));
  app.add_option("--trials", settings.trials, "completed trials per epoch")->default_val(settings.trials)->check(CLI::Range(10, 1000));
  app.add_option("--seed", settings.seed, "seed family of the robots, the reference and the optimisers")->default_val(settings.seed);
  app.add_option("--jobs", settings.jobs, "threads (results do not depend on it)")->default_val(settings.jobs)->check(CLI::Range(1, 256));
  app.add_option("--methods", settings.methods, "algorithms; the first is the one the others are paired against")
      ->default_str("ucl nelder-mead annealing");
  app.add_option("--validation-trials", settings.validation_trials, "trials behind each start/end specific resistance")
      ->default_val(settings.validation_trials)
      ->check(CLI::Range(1, 1000));
  app.add_option("--converge-run", settings.convergence.run, "proposals of one gait in a row that count as converged")
      ->default_val(settings.convergence.run)
      ->check(CLI::Range(1, 1000));
  app.add_option("--converge-by", settings.convergence.by_trial, "converged within: the run starts at or before this trial")
      ->default_val(settings.convergence.by_trial)
      ->check(CLI::Range(1, 1000));
  AddReferenceOptions(app, settings);
  AddGapOptions(app, settings.gap);
  app.add_option("--study", settings.study_file, "study file for space, gait, trial and cost (default: the paper's bound)");
  app.add_option("--crude-model", settings.crude_model_file, "model file of the prior's crude model (default: compiled defaults)");
  app.add_option("--physical-model", settings.physical_model_file,
                 "model file of the physical robot, e.g. deploy/models/qrhex-heavy.json (default: crude with gamma "
                 "perturbed, battery 1 cm forward)");
  app.add_option("--settings", settings.algorithm_settings,
                 "METHOD=JSON: extra \"algorithm\" settings of a method, e.g. --settings 'ucl={\"refit_every\": 5}'");
  app.add_option("--height-source", settings.height_source,
                 "mocap: the optimisers are told each trial's motion-capture cost; imu: its cost with S from the "
                 "robot's simulated IMU (regret, references and validations stay on motion capture)")
      ->default_val(settings.height_source)
      ->check(CLI::IsMember({"mocap", "imu"}));
  app.add_option("--imu-rate", settings.imu.rate_hz, "imu: IMU sample rate, Hz, a whole multiple of --gap-mocap-rate")
      ->default_val(settings.imu.rate_hz);
  app.add_option("--imu-noise-density", settings.imu.noise.accel_noise_density, "imu: accelerometer white noise, m/s^2/sqrt(Hz)")
      ->default_val(settings.imu.noise.accel_noise_density);
  app.add_option("--imu-bias-sd", settings.imu.noise.accel_bias_sd, "imu: turn-on bias per axis, m/s^2")
      ->default_val(settings.imu.noise.accel_bias_sd);
  app.add_option("--imu-bias-walk", settings.imu.noise.accel_bias_walk, "imu: bias random walk, m/s^2/sqrt(s)")
      ->default_val(settings.imu.noise.accel_bias_walk);
  app.add_option("--imu-attitude-offset", settings.imu.noise.attitude_offset_sd_rad, "imu: attitude error held over a trial, rad")
      ->default_val(settings.imu.noise.attitude_offset_sd_rad);
  app.add_option("--imu-attitude-noise", settings.imu.noise.attitude_noise_sd_rad, "imu: attitude error per sample, rad")
      ->default_val(settings.imu.noise.attitude_noise_sd_rad);
  app.add_option_function<std::vector<double>>(
         "--imu-position", [&settings](const std::vector<double>& at) { settings.imu.mount = {at[0], at[1]}; },
         "imu: where the IMU sits, X,Z m from the body centre, body frame (default 0,0)")
      ->expected(2)->delimiter(',')->check(CLI::Range(-0.5, 0.5));
  app.add_flag("--imu-lever-arm", settings.imu.lever_arm,
               "imu: move the IMU's readings to the body centre with its gyroscope (a robot's imu.lever_arm_m)");
  app.add_option("--svg", settings.svg_path, "SVG of cumulative regret")->default_val(settings.svg_path);
  app.add_option("--json", settings.json_path, "write every number as JSON to this file");
}

sim::ModelParams DefaultPhysical(sim::ModelParams crude) {
  crude.leg_stiffness_n_per_m *= 1.3;
  crude.joint_damping_nms_per_rad *= 1.5;
  crude.max_joint_torque_nm *= 0.85;
  crude.leg_mass_kg *= 1.25;
  crude.com_offset_x_m += 0.01;
  return crude;
}

}  // namespace gaitopt::bench
