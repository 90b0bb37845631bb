// The planar (sagittal) QRHex simulator: our own small force-based rigid-body model, no
// physics engine. A Body (sim-agent) runs trials in it; calibration (eq. 1) searches over four of its
// parameters. It is steppable so that an agent can pace it in real time:
//
//   QrhexModel model(params);               // params.Valid() required
//   if (Status s = model.Start(spec); !s.ok()) ...;
//   while (!model.Done()) model.Advance(wall_clock_s);
//   Result<TrialRecord> record = model.Finish();
//
// For hardware emulation the joints can instead track targets set from outside (StartExternal,
// SetJointTargets, Advance without end), and the model reports what a motor driver would: joint angle,
// velocity and effort, and the body pose a motion-capture system would see.
//
// Formulation (all forces explicit, integrated with fixed-step semi-implicit Euler: velocities first,
// then positions with the new velocities):
//  - Body: one rigid body in the x-z plane (x forward, z up), state x, z, pitch (nose up positive) of its
//    centre of mass and their rates. Mass = total mass minus the four leg masses; inertia of a uniform box
//    body_length_m x body_height_m. Hips at +-hip_x_m along the body axis and hip_z_m above the body's
//    centre line; Table I (body height 10 cm, hip height 5 cm) is read as hips 5 cm above the bottom plate,
//    i.e. on the centre line, so hip_z_m = 0 by default.
//  - Each leg is a series-elastic chain: a motor shaft (1 DOF, rotor_inertia_kgm2) mounted on the body,
//    a foot point mass (2 DOF, leg_mass_kg) and a massless compliant leg between hip and foot made of a
//    radial spring-damper (leg_rest_length_m, leg_stiffness_n_per_m, leg_damping_ns_per_m) and a stiff
//    torsional spring-damper tying the foot's angle about the hip to the shaft angle. Every internal force
//    and torque acts with its reaction on the body, so momentum is conserved by construction and the model
//    conserves energy when damping, friction and motor torque are off.
//  - Motors: a PD on the joint angle (shaft relative to body, what an encoder measures) and its rate,
//    tracking the Buehler clock reference, clamped to +-max_joint_torque_nm; viscous joint damping in the
//    bearing. Leg angle 0 = leg straight down from the hip, positive = forward rotation (clockwise seen
//    with x to the right), so in stance the foot moves backward and the robot walks towards +x.
//  - Motor electrical model (energy for specific resistance): each motor is an equivalent DC motor with
//    torque constant k_t and winding resistance R: current i = tau / k_t, copper loss i^2 R, shaft power
//    tau * omega (omega the joint rate). The drives do not regenerate: each draws
//    max(0, tau * omega + i^2 R) from the battery. TrialRecord::energy_j is the integral of that sum.
//  - Ground z = 0: penalty contact (spring-damper that only pushes) on each foot and on the four corners
//    of the body box (the bound taps its tail). Foot friction is Coulomb, velocity-level: the tangential
//    force that would stop the foot within the step, capped at friction_coefficient * normal force. Body
//    friction is a stiff viscous stick (0.25 * body mass / dt) capped the same way.
//  - dt_s defaults to 0.5 ms: the stiffest mode (foot on the ground spring) has omega*dt ~ 0.4.
//
// Initial state: the body is placed level with all legs at the clock's t = 0 angles and at rest length,
// its lowest point (a foot or a body corner) drop_height_m above the ground; the legs are then held at
// those angles for settle_s (not recorded) so the robot is standing at rest when the trial starts. The
// trial's x origin is the body centre at that moment.
//
// Errors are values (Status / Result); nothing here throws or aborts on bad input. Not thread-safe: one
// thread drives one model; separate models are independent.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "gait/buehler_clock.h"
#include "gait/status.h"
#include "gait/trace.h"
#include "sim-agent/detail/qrhex_dynamics.h"

namespace gaitopt::sim {

// Model parameters, SI units. Defaults describe QRHex (paper Table I) with plausible guesses where the
// paper is silent. The first four are the calibration parameters gamma of eq. 1.
struct ModelParams {
  // --- calibration parameters gamma (eq. 1) ---
  double leg_stiffness_n_per_m = 2000.0;     // radial leg spring, [100, 1e5]
  double joint_damping_nms_per_rad = 0.02;   // viscous hip-bearing damping, [0, 2]
  double max_joint_torque_nm = 3.0;          // motor torque limit, [0, 50]
  double leg_mass_kg = 0.04;                 // each leg, lumped at the foot, [0.005, 0.5]

  // --- leg ---
  double leg_rest_length_m = 0.15;                 // hip-to-foot at rest, [0.05, 0.4]
  double leg_damping_ns_per_m = 8.0;               // radial damping, [0, 200]
  double leg_torsion_stiffness_nm_per_rad = 50.0;  // foot angle about hip vs shaft angle, [1, 1000]
  double leg_torsion_damping_nms_per_rad = 0.05;   // [0, 5]
  double rotor_inertia_kgm2 = 2e-4;                // motor rotor + hub about the hip, [1e-6, 1e-2]

  // --- motor (a T-Motor U8-class direct drive, KV about 100; assumed, not measured) ---
  double torque_constant_nm_per_a = 0.0955;  // k_t = 60 / (2 pi KV) at KV 100, [0.005, 2]
  double winding_resistance_ohm = 0.186;     // equivalent winding resistance, [0, 20]

  // --- joint PD controller (tracks the Buehler clock) ---
  double kp_nm_per_rad = 15.0;    // [0, 1000]
  double kd_nms_per_rad = 0.25;   // [0, 10]

  // --- body (Table I) ---
  double total_mass_kg = 4.225;   // including legs and battery, (4 * leg_mass_kg + 0.1, 50]
  double body_length_m = 0.45;    // box used for inertia and body-ground contact, [0.1, 2]
  double body_height_m = 0.10;    // [0.01, 0.5]
  double hip_x_m = 0.18;          // hips at +hip_x_m (front) and -hip_x_m (rear), (0, body_length_m / 2]
  double hip_z_m = 0.0;           // hip height above the body centre line, [-body_height_m/2, body_height_m/2]
  double com_offset_x_m = 0.0;    // centre of mass ahead of the geometric centre (battery), |.| <= hip_x_m / 2

  // --- ground ---
  double friction_coefficient = 0.8;            // Coulomb mu, feet and body, [0, 3]
  double ground_stiffness_n_per_m = 2e4;        // per contact point, [1e3, 1e6]
  double ground_damping_ns_per_m = 40.0;        // foot contact, [0, 1000]
  double body_ground_damping_ns_per_m = 300.0;  // body corner contact, [0, 1e4]

  // --- integration and start ---
  double dt_s = 5e-4;           // fixed step, [1e-5, 2e-3], and small enough for the stiffest mode
  double settle_s = 1.0;        // legs held at the t = 0 angles before the trial, [0, 10]
  double drop_height_m = 0.0;   // clearance of the lowest point at the start of settling, [0, 1]

  // True when every field is in range and dt_s is small enough for the explicit integration of the
  // stiffest spring and damper; otherwise *why (if not null) names the field and the allowed range.
  bool Valid(std::string* why) const;
};

struct TrialSpec {
  BuehlerGait gait;
  double duration_s = 30.0;       // (0, 600]
  double sample_rate_hz = 100.0;  // [1, 2000]
};

struct TrialRecord {
  Trace trace;                    // round(duration_s * sample_rate_hz) samples at t = k / sample_rate_hz
  std::vector<double> pitch_rad;  // the body's pitch (nose up positive) at each of those samples
  double energy_j = 0.0;          // battery (electrical) energy of the motors, J (see the motor model)
  double mechanical_work_j = 0.0; // net shaft work, integral of sum tau * joint rate (signed), J
  double copper_loss_j = 0.0;     // integral of sum i^2 R, J
  double mass_kg = 0.0;           // total robot mass
};

class QrhexModel {
 public:
  // Requires params.Valid(nullptr) (checked with assert: a programmer error).
  explicit QrhexModel(ModelParams params);

  // Validates spec (gait.Valid, duration_s in (0, 600], sample_rate_hz in [1, 2000]), resets the state,
  // places the robot and lets it settle (params.settle_s). On failure the model is left not started.
  Status Start(const TrialSpec& spec);
  // As Start, but the legs stand and settle at the clock's t = 0 angles plus start_offset_rad (finite,
  // |.| <= pi); from t = 0 the PD pulls them onto the clock. The reality gap's leg-angle jitter.
  Status Start(const TrialSpec& spec, const std::array<double, kLegCount>& start_offset_rad);

  // Emulation: joints track targets set from outside instead of the Buehler clock; time runs unbounded.
  // Stands and settles like Start with the legs held at joint_angles_rad (finite), which are also the
  // first targets (at zero velocity); time_s() is then 0. Fails, leaving the model not started, on a
  // non-finite angle.
  Status StartExternal(const std::array<double, kLegCount>& joint_angles_rad);
  // The PD set-points from now on (external mode only; ignored otherwise). Non-finite values are ignored
  // per leg, keeping that leg's previous target.
  void SetJointTargets(const std::array<double, kLegCount>& angle_rad,
                       const std::array<double, kLegCount>& velocity_radps);
  // True after StartExternal (until the next Start).
  bool external() const { return mode_ == Mode::kExternal; }

  // Integrates up to min(until_s, duration) of trial time, recording trace samples on the way; returns
  // the trial time reached (a whole number of steps). Stops early, with Done() true, if the state goes
  // non-finite. No-op before a successful Start. In external mode it integrates up to until_s with no
  // end and no trace; after a divergence (diverged() true) it does nothing more.
  double Advance(double until_s);

  // True once the whole trial is integrated (or it diverged). Always false in external mode.
  bool Done() const;
  // True when the state went non-finite or ran away.
  bool diverged() const { return diverged_; }

  // The trial's record. Fails if the trial is not started or not Done(), or if the state diverged.
  Result<TrialRecord> Finish();

  // Start + Advance(duration) + Finish.
  Result<TrialRecord> Run(const TrialSpec& spec);

  // --- read-only state, for tests and monitoring ---
  double time_s() const { return static_cast<double>(step_index_) * params_.dt_s; }
  double body_x_m() const;          // geometric body centre, trial frame
  double body_z_m() const;          // geometric body centre height above the ground
  double pitch_rad() const { return state_.body.pitch; }   // nose up positive
  double body_vx_mps() const { return state_.body.vx; }    // centre of mass
  double body_vz_mps() const { return state_.body.vz; }
  double pitch_rate_radps() const { return state_.body.omega; }
  // The world velocity (x, z) of the body point at (x_m, z_m) from the geometric centre, body frame, m/s.
  std::pair<double, double> body_point_velocity_mps(double x_m, double z_m) const;
  double joint_angle_rad(int leg) const;                   // shaft relative to body, unwrapped
  double joint_velocity_radps(int leg) const;              // its rate
  double joint_effort_nm(int leg) const { return motors_.torque_nm[leg]; }  // motor torque of the last step
  // Kinetic + gravitational + spring (leg, torsion, ground penalty) energy, J.
  double MechanicalEnergy() const { return dynamics_.MechanicalEnergy(state_); }
  // Total horizontal momentum of body and feet, kg m/s (conserved without friction).
  double HorizontalMomentum() const { return dynamics_.HorizontalMomentum(state_); }
  // Angular momentum about the robot's centre of mass, kg m^2/s, counter-clockwise (conserved in flight).
  double AngularMomentum() const { return dynamics_.AngularMomentum(state_); }
  // Since the start of the trial (settling excluded): battery energy, net shaft work, copper loss, J.
  double motor_energy_j() const { return energy_j_; }
  double mechanical_work_j() const { return work_j_; }
  double copper_loss_j() const { return copper_loss_j_; }
  bool foot_in_contact(int leg) const { return contacts_.foot[leg]; }
  bool body_in_contact() const;
  const ModelParams& params() const { return params_; }

 private:
  enum class Mode { kIdle, kClock, kExternal };
  // Places the robot at joint_angles_rad and holds them there for settle_s; resets time and energy.
  void StandAndSettle(const std::array<double, kLegCount>& joint_angles_rad);
  // The clock's targets at t_s, bit for bit BuehlerClock::LegAngle/LegVelocity, legs sharing a phase
  // computed once.
  void ComputeTargets(double t_s, std::array<detail::LegTarget, kLegCount>* targets) const;
  void RecordSamplesUpTo(double prev_x, double prev_z, double prev_pitch);
  double AdvanceExternal(double until_s);
  // One step with these targets: integrates, books the motors' energy, checks for divergence.
  bool StepOnce(const std::array<detail::LegTarget, kLegCount>& targets);
  bool StateFinite() const;

  ModelParams params_;
  detail::Dynamics dynamics_;
  detail::State state_;
  detail::Contacts contacts_;
  BuehlerClock clock_;
  TrialSpec spec_;
  Mode mode_ = Mode::kIdle;
  std::array<detail::LegTarget, kLegCount> external_targets_;
  std::array<double, kLegCount> leg_cycle_offset_ = {};  // leg_phase_rad / 2 pi
  std::array<int, kLegCount> same_phase_as_ = {0, 1, 2, 3};  // first leg with the same phase
  detail::MotorReadout motors_;
  bool started_ = false;
  bool diverged_ = false;
  double diverged_at_s_ = 0.0;
  long long step_index_ = 0;
  long long total_steps_ = 0;
  long long sample_count_ = 0;
  long long next_sample_ = 0;
  double x_origin_m_ = 0.0;
  double next_sample_s_ = 0.0;  // t of sample next_sample_
  double energy_j_ = 0.0;
  double work_j_ = 0.0;
  double copper_loss_j_ = 0.0;
  Trace trace_;
  std::vector<double> pitch_;
};

}  // namespace gaitopt::sim
