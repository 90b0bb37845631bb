#include "sim-agent/qrhex_model.h"
#include "gait/trial_limits.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <sstream>
#include <utility>

#include "gait/cost.h"

namespace gaitopt::sim {
namespace {

// Explicit (semi-implicit Euler) stability: for x'' = -w^2 x - gamma x' the step is stable while
// (w dt)^2 + 2 gamma dt < 4. We ask for half of that.
constexpr double kStabilityLimit = 2.0;
// Beyond this the state is treated as diverged, like a non-finite one.
constexpr double kRunawayPosition_m = 1e4;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

std::string Number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// value in [lower, upper] (or (lower, upper] when lower_open), finite.
bool InRange(const char* field, double value, double lower, double upper, std::string* why,
             bool lower_open = false) {
  const bool ok = std::isfinite(value) && (lower_open ? value > lower : value >= lower) && value <= upper;
  if (ok) return true;
  return Fail(why, std::string(field) + " must be in " + (lower_open ? "(" : "[") + Number(lower) + ", " +
                       Number(upper) + "], got " + Number(value));
}

// Largest dt with (w dt)^2 + 2 gamma dt <= kStabilityLimit, for w^2 = stiffness/inertia and
// gamma = damping/inertia summed over the springs and dampers acting on the mode.
double MaxStableStep(double omega_squared, double gamma) {
  if (omega_squared <= 0.0) return gamma > 0.0 ? kStabilityLimit / (2.0 * gamma) : 1e9;
  return (-gamma + std::sqrt(gamma * gamma + kStabilityLimit * omega_squared)) / omega_squared;
}

bool StepStable(const ModelParams& p, std::string* why) {
  const double foot_inertia = p.leg_mass_kg * p.leg_rest_length_m * p.leg_rest_length_m;
  struct Mode {
    const char* what;
    double omega_squared;
    double gamma;
  };
  const Mode modes[] = {
      {"the foot on the ground (ground_stiffness_n_per_m + leg_stiffness_n_per_m, ground_damping_ns_per_m + "
       "leg_damping_ns_per_m, over leg_mass_kg)",
       (p.ground_stiffness_n_per_m + p.leg_stiffness_n_per_m) / p.leg_mass_kg,
       (p.ground_damping_ns_per_m + p.leg_damping_ns_per_m) / p.leg_mass_kg},
      {"the leg torsion and joint PD (leg_torsion_*, kp_nm_per_rad, kd_nms_per_rad, joint_damping_nms_per_rad "
       "over rotor_inertia_kgm2 and the foot's inertia about the hip)",
       p.leg_torsion_stiffness_nm_per_rad / foot_inertia +
           (p.leg_torsion_stiffness_nm_per_rad + p.kp_nm_per_rad) / p.rotor_inertia_kgm2,
       p.leg_torsion_damping_nms_per_rad / foot_inertia +
           (p.leg_torsion_damping_nms_per_rad + p.kd_nms_per_rad + p.joint_damping_nms_per_rad) /
               p.rotor_inertia_kgm2},
  };
  for (const Mode& mode : modes) {
    const double max_dt = MaxStableStep(mode.omega_squared, mode.gamma);
    if (p.dt_s > max_dt)
      return Fail(why, "dt_s = " + Number(p.dt_s) + " is too large for " + mode.what + ": need dt_s <= " +
                           Number(max_dt));
  }
  return true;
}

detail::Coefficients MakeCoefficients(const ModelParams& p) {
  detail::Coefficients c;
  c.dt_s = p.dt_s;
  c.gravity_mps2 = kGravity;
  c.body_mass_kg = p.total_mass_kg - kLegCount * p.leg_mass_kg;
  c.body_inertia_kgm2 =
      c.body_mass_kg * (p.body_length_m * p.body_length_m + p.body_height_m * p.body_height_m) / 12.0;
  c.foot_mass_kg = p.leg_mass_kg;
  c.rotor_inertia_kgm2 = p.rotor_inertia_kgm2;
  c.leg_rest_length_m = p.leg_rest_length_m;
  c.leg_stiffness_n_per_m = p.leg_stiffness_n_per_m;
  c.leg_damping_ns_per_m = p.leg_damping_ns_per_m;
  c.torsion_stiffness_nm_per_rad = p.leg_torsion_stiffness_nm_per_rad;
  c.torsion_damping_nms_per_rad = p.leg_torsion_damping_nms_per_rad;
  c.joint_damping_nms_per_rad = p.joint_damping_nms_per_rad;
  c.kp_nm_per_rad = p.kp_nm_per_rad;
  c.kd_nms_per_rad = p.kd_nms_per_rad;
  c.max_torque_nm = p.max_joint_torque_nm;
  c.copper_loss_per_nm2 = p.winding_resistance_ohm / (p.torque_constant_nm_per_a * p.torque_constant_nm_per_a);
  c.friction_coefficient = p.friction_coefficient;
  c.ground_stiffness_n_per_m = p.ground_stiffness_n_per_m;
  c.foot_ground_damping_ns_per_m = p.ground_damping_ns_per_m;
  c.body_ground_damping_ns_per_m = p.body_ground_damping_ns_per_m;
  // Stiff enough that a resting body creeps by millimetres per second, soft enough to be stable.
  c.body_stick_damping_ns_per_m = 0.25 * c.body_mass_kg / p.dt_s;
  const double com = p.com_offset_x_m;
  const double half_length = 0.5 * p.body_length_m, half_height = 0.5 * p.body_height_m;
  c.hip_body = {detail::Vec2{p.hip_x_m - com, p.hip_z_m}, detail::Vec2{p.hip_x_m - com, p.hip_z_m},
                detail::Vec2{-p.hip_x_m - com, p.hip_z_m}, detail::Vec2{-p.hip_x_m - com, p.hip_z_m}};
  c.corner_body = {detail::Vec2{half_length - com, -half_height}, detail::Vec2{-half_length - com, -half_height},
                   detail::Vec2{half_length - com, half_height}, detail::Vec2{-half_length - com, half_height}};
  c.centre_body = {-com, 0.0};
  return c;
}

}  // namespace

bool ModelParams::Valid(std::string* why) const {
  return InRange("leg_stiffness_n_per_m", leg_stiffness_n_per_m, 100.0, 1e5, why) &&
         InRange("joint_damping_nms_per_rad", joint_damping_nms_per_rad, 0.0, 2.0, why) &&
         InRange("max_joint_torque_nm", max_joint_torque_nm, 0.0, 50.0, why) &&
         InRange("leg_mass_kg", leg_mass_kg, 0.005, 0.5, why) &&
         InRange("leg_rest_length_m", leg_rest_length_m, 0.05, 0.4, why) &&
         InRange("leg_damping_ns_per_m", leg_damping_ns_per_m, 0.0, 200.0, why) &&
         InRange("leg_torsion_stiffness_nm_per_rad", leg_torsion_stiffness_nm_per_rad, 1.0, 1000.0, why) &&
         InRange("leg_torsion_damping_nms_per_rad", leg_torsion_damping_nms_per_rad, 0.0, 5.0, why) &&
         InRange("rotor_inertia_kgm2", rotor_inertia_kgm2, 1e-6, 1e-2, why) &&
         InRange("torque_constant_nm_per_a", torque_constant_nm_per_a, 0.005, 2.0, why) &&
         InRange("winding_resistance_ohm", winding_resistance_ohm, 0.0, 20.0, why) &&
         InRange("kp_nm_per_rad", kp_nm_per_rad, 0.0, 1000.0, why) &&
         InRange("kd_nms_per_rad", kd_nms_per_rad, 0.0, 10.0, why) &&
         InRange("total_mass_kg", total_mass_kg, kLegCount * leg_mass_kg + 0.1, 50.0, why, true) &&
         InRange("body_length_m", body_length_m, 0.1, 2.0, why) &&
         InRange("body_height_m", body_height_m, 0.01, 0.5, why) &&
         InRange("hip_x_m", hip_x_m, 0.0, 0.5 * body_length_m, why, true) &&
         InRange("hip_z_m", hip_z_m, -0.5 * body_height_m, 0.5 * body_height_m, why) &&
         InRange("com_offset_x_m", com_offset_x_m, -0.5 * hip_x_m, 0.5 * hip_x_m, why) &&
         InRange("friction_coefficient", friction_coefficient, 0.0, 3.0, why) &&
         InRange("ground_stiffness_n_per_m", ground_stiffness_n_per_m, 1e3, 1e6, why) &&
         InRange("ground_damping_ns_per_m", ground_damping_ns_per_m, 0.0, 1000.0, why) &&
         InRange("body_ground_damping_ns_per_m", body_ground_damping_ns_per_m, 0.0, 1e4, why) &&
         InRange("dt_s", dt_s, 1e-5, 2e-3, why) && InRange("settle_s", settle_s, 0.0, 10.0, why) &&
         InRange("drop_height_m", drop_height_m, 0.0, 1.0, why) && StepStable(*this, why);
}

QrhexModel::QrhexModel(ModelParams params)
    : params_(std::move(params)), dynamics_(MakeCoefficients(params_)), clock_(BuehlerGait{}) {
  assert(params_.Valid(nullptr));
}

Status QrhexModel::Start(const TrialSpec& spec) { return Start(spec, {0.0, 0.0, 0.0, 0.0}); }

Status QrhexModel::Start(const TrialSpec& spec, const std::array<double, kLegCount>& start_offset_rad) {
  started_ = false;
  mode_ = Mode::kIdle;
  std::string why;
  if (!spec.gait.Valid(&why)) return Status::InvalidArgument("gait: " + why);
  if (!std::isfinite(spec.duration_s) || spec.duration_s <= 0.0 || spec.duration_s > kMaxTrialDurationS)
    return Status::InvalidArgument("duration_s must be in (0, 600], got " + Number(spec.duration_s));
  if (!std::isfinite(spec.sample_rate_hz) || spec.sample_rate_hz < kMinSampleRateHz ||
      spec.sample_rate_hz > kMaxSampleRateHz)
    return Status::InvalidArgument("sample_rate_hz must be in [1, 2000], got " + Number(spec.sample_rate_hz));
  const long long samples = std::llround(spec.duration_s * spec.sample_rate_hz);
  if (samples < 1)
    return Status::InvalidArgument("duration_s * sample_rate_hz must give at least one sample, got " +
                         Number(spec.duration_s * spec.sample_rate_hz));
  for (int leg = 0; leg < kLegCount; ++leg) {
    if (!std::isfinite(start_offset_rad[leg]) || std::abs(start_offset_rad[leg]) > std::numbers::pi)
      return Status::InvalidArgument("start_offset_rad[" + std::to_string(leg) + "] must be in [-pi, pi], got " +
                           Number(start_offset_rad[leg]));
  }

  spec_ = spec;
  clock_ = BuehlerClock(spec.gait);
  for (int leg = 0; leg < kLegCount; ++leg) {
    leg_cycle_offset_[leg] = spec.gait.leg_phase_rad[leg] / kTwoPi;
    same_phase_as_[leg] = leg;
    for (int earlier = 0; earlier < leg; ++earlier) {
      if (spec.gait.leg_phase_rad[earlier] == spec.gait.leg_phase_rad[leg]) {
        same_phase_as_[leg] = earlier;
        break;
      }
    }
  }
  sample_count_ = samples;
  next_sample_ = 0;
  next_sample_s_ = 0.0;
  total_steps_ = static_cast<long long>(std::ceil(spec.duration_s / params_.dt_s - 1e-9));
  trace_ = Trace{};
  trace_.sample_rate_hz = spec.sample_rate_hz;
  pitch_.clear();
  for (std::vector<double>* channel : {&trace_.t_s, &trace_.z_m, &trace_.x_m, &trace_.y_m, &pitch_})
    channel->reserve(static_cast<std::size_t>(samples));

  // Stand the robot on its legs at the clock's t = 0 angles and hold them there while it settles.
  std::array<double, kLegCount> start_angles;
  for (int leg = 0; leg < kLegCount; ++leg) start_angles[leg] = clock_.LegAngle(leg, 0.0) + start_offset_rad[leg];
  StandAndSettle(start_angles);
  mode_ = Mode::kClock;
  started_ = true;
  return Status::Ok();
}

Status QrhexModel::StartExternal(const std::array<double, kLegCount>& joint_angles_rad) {
  started_ = false;
  mode_ = Mode::kIdle;
  for (int leg = 0; leg < kLegCount; ++leg) {
    if (!std::isfinite(joint_angles_rad[leg]))
      return Status::InvalidArgument("joint_angles_rad[" + std::to_string(leg) + "] must be finite, got " +
                           Number(joint_angles_rad[leg]));
  }
  trace_ = Trace{};
  StandAndSettle(joint_angles_rad);
  for (int leg = 0; leg < kLegCount; ++leg) external_targets_[leg] = {joint_angles_rad[leg], 0.0};
  mode_ = Mode::kExternal;
  started_ = true;
  return Status::Ok();
}

void QrhexModel::SetJointTargets(const std::array<double, kLegCount>& angle_rad,
                                 const std::array<double, kLegCount>& velocity_radps) {
  if (mode_ != Mode::kExternal) return;
  for (int leg = 0; leg < kLegCount; ++leg) {
    if (std::isfinite(angle_rad[leg]) && std::isfinite(velocity_radps[leg]))
      external_targets_[leg] = {angle_rad[leg], velocity_radps[leg]};
  }
}

void QrhexModel::StandAndSettle(const std::array<double, kLegCount>& joint_angles_rad) {
  step_index_ = 0;
  energy_j_ = work_j_ = copper_loss_j_ = 0.0;
  diverged_ = false;
  diverged_at_s_ = 0.0;
  std::array<detail::LegTarget, kLegCount> hold;
  for (int leg = 0; leg < kLegCount; ++leg) hold[leg] = {joint_angles_rad[leg], 0.0};
  state_ = dynamics_.RestingPose(joint_angles_rad, params_.drop_height_m);
  contacts_ = detail::Contacts{};
  motors_ = detail::MotorReadout{};
  const long long settle_steps = std::llround(params_.settle_s / params_.dt_s);
  for (long long n = 0; n < settle_steps; ++n) dynamics_.Step(hold, &state_, &contacts_, &motors_);
  x_origin_m_ = 0.0;
  x_origin_m_ = body_x_m();
  if (!StateFinite()) diverged_ = true;
}

void QrhexModel::ComputeTargets(double t_s, std::array<detail::LegTarget, kLegCount>* targets) const {
  // The same expressions as BuehlerClock::LegAngle and LegVelocity, evaluated once per distinct phase.
  const BuehlerGait& g = spec_.gait;
  for (int leg = 0; leg < kLegCount; ++leg) {
    if (same_phase_as_[leg] != leg) {
      (*targets)[leg] = (*targets)[same_phase_as_[leg]];
      continue;
    }
    const double cycles = g.frequency_hz * t_s + leg_cycle_offset_[leg];
    const double whole = std::floor(cycles);
    const double s = cycles - whole;
    double within, rate;
    if (s < g.duty) {
      within = (s / g.duty) * g.sweep_rad;
      rate = g.frequency_hz * g.sweep_rad / g.duty;
    } else {
      within = g.sweep_rad + ((s - g.duty) / (1.0 - g.duty)) * (kTwoPi - g.sweep_rad);
      rate = g.frequency_hz * (kTwoPi - g.sweep_rad) / (1.0 - g.duty);
    }
    (*targets)[leg] = {g.offset_rad + kTwoPi * whole + within, rate};
  }
}

void QrhexModel::RecordSamplesUpTo(double prev_x, double prev_z, double prev_pitch) {
  // Samples falling inside the step just taken, linearly interpolated between its ends.
  const double dt = params_.dt_s;
  const double t_end = time_s();
  const double t_begin = t_end - dt;
  const double x = body_x_m(), z = body_z_m();
  while (next_sample_ < sample_count_) {
    const double t_sample = next_sample_s_;
    if (t_sample > t_end + 1e-12) break;
    const double w = std::clamp((t_sample - t_begin) / dt, 0.0, 1.0);
    trace_.t_s.push_back(t_sample);
    trace_.x_m.push_back(prev_x + w * (x - prev_x));
    trace_.z_m.push_back(prev_z + w * (z - prev_z));
    trace_.y_m.push_back(0.0);
    pitch_.push_back(prev_pitch + w * (pitch_rad() - prev_pitch));
    ++next_sample_;
    next_sample_s_ = static_cast<double>(next_sample_) / spec_.sample_rate_hz;
  }
}

bool QrhexModel::StepOnce(const std::array<detail::LegTarget, kLegCount>& targets) {
  dynamics_.Step(targets, &state_, &contacts_, &motors_);
  const double dt = params_.dt_s;
  energy_j_ += dt * motors_.battery_w;
  work_j_ += dt * motors_.work_w;
  copper_loss_j_ += dt * motors_.copper_loss_w;
  ++step_index_;
  if (StateFinite()) return true;
  diverged_ = true;
  diverged_at_s_ = time_s();
  return false;
}

double QrhexModel::Advance(double until_s) {
  if (!started_ || Done() || std::isnan(until_s)) return time_s();
  if (mode_ == Mode::kExternal) return AdvanceExternal(until_s);
  long long last_step = total_steps_;
  if (until_s < spec_.duration_s)
    last_step = std::clamp(static_cast<long long>(std::floor(until_s / params_.dt_s + 1e-9)), 0LL, total_steps_);
  std::array<detail::LegTarget, kLegCount> targets;
  while (step_index_ < last_step) {
    // Only steps that contain a sample time pay for reading the body centre before and after.
    const double t_s = time_s();
    const bool sampling = next_sample_ < sample_count_ && next_sample_s_ <= t_s + params_.dt_s + 1e-12;
    const double prev_x = sampling ? body_x_m() : 0.0, prev_z = sampling ? body_z_m() : 0.0;
    const double prev_pitch = sampling ? pitch_rad() : 0.0;
    ComputeTargets(t_s, &targets);
    if (!StepOnce(targets)) break;
    if (sampling) RecordSamplesUpTo(prev_x, prev_z, prev_pitch);
  }
  return time_s();
}

double QrhexModel::AdvanceExternal(double until_s) {
  if (diverged_ || !(until_s > time_s())) return time_s();
  const double last = std::floor(until_s / params_.dt_s + 1e-9);
  // Unbounded time, but a step count that fits: the caller asked for more than ~1e15 steps otherwise.
  const long long last_step = last < 1e15 ? static_cast<long long>(last) : step_index_;
  while (step_index_ < last_step)
    if (!StepOnce(external_targets_)) break;
  return time_s();
}

bool QrhexModel::Done() const {
  return started_ && mode_ == Mode::kClock && (diverged_ || step_index_ >= total_steps_);
}

Result<TrialRecord> QrhexModel::Finish() {
  if (!started_) return Status::InvalidArgument("no trial started");
  if (mode_ == Mode::kExternal) return Status::InvalidArgument("external (emulation) mode records no trial");
  if (!Done())
    return Status::InvalidArgument("trial not finished: at t = " + Number(time_s()) + " s of " + Number(spec_.duration_s) +
                         " s");
  started_ = false;
  if (diverged_)
    return Status::InvalidArgument("simulation diverged (non-finite or runaway body state) at t = " +
                         Number(diverged_at_s_) + " s of the trial");
  if (static_cast<long long>(trace_.t_s.size()) != sample_count_)
    return Status::InvalidArgument("internal error: recorded " + std::to_string(trace_.t_s.size()) + " of " +
                         std::to_string(sample_count_) + " samples");
  TrialRecord record;
  record.trace = std::move(trace_);
  record.pitch_rad = std::move(pitch_);
  record.energy_j = energy_j_;
  record.mechanical_work_j = work_j_;
  record.copper_loss_j = copper_loss_j_;
  record.mass_kg = params_.total_mass_kg;
  trace_ = Trace{};
  return record;
}

Result<TrialRecord> QrhexModel::Run(const TrialSpec& spec) {
  if (Status status = Start(spec); !status.ok()) return status;
  Advance(spec.duration_s);
  return Finish();
}

double QrhexModel::body_x_m() const {
  return dynamics_.BodyPoint(state_.body, dynamics_.coefficients().centre_body).x - x_origin_m_;
}

double QrhexModel::body_z_m() const {
  return dynamics_.BodyPoint(state_.body, dynamics_.coefficients().centre_body).z;
}

std::pair<double, double> QrhexModel::body_point_velocity_mps(double x_m, double z_m) const {
  const detail::BodyState& b = state_.body;
  const detail::Vec2& centre = dynamics_.coefficients().centre_body;
  // The point's offset from the centre of mass, in the world; v = v_com + omega x r (planar).
  const double rx = centre.x + x_m, rz = centre.z + z_m;
  const double wx = b.cos_pitch * rx - b.sin_pitch * rz, wz = b.sin_pitch * rx + b.cos_pitch * rz;
  return {b.vx - b.omega * wz, b.vz + b.omega * wx};
}

double QrhexModel::joint_angle_rad(int leg) const { return state_.legs[leg].shaft_rad + state_.body.pitch; }

double QrhexModel::joint_velocity_radps(int leg) const {
  return state_.legs[leg].shaft_radps + state_.body.omega;
}

bool QrhexModel::body_in_contact() const {
  return std::any_of(contacts_.corner.begin(), contacts_.corner.end(), [](bool c) { return c; });
}

bool QrhexModel::StateFinite() const {
  const detail::BodyState& b = state_.body;
  const double values[] = {b.x, b.z, b.pitch, b.vx, b.vz, b.omega};
  for (double v : values)
    if (!std::isfinite(v)) return false;
  return std::abs(b.x) < kRunawayPosition_m && std::abs(b.z) < kRunawayPosition_m;
}

}  // namespace gaitopt::sim
