// The gait cost of the paper (eqs. 2-4) and specific resistance.
//
// Z = |FFT(taper * (z - mean z))| of the height samples after the settle time (the taper is 1 unless
// CostSettings::taper says otherwise). For each harmonic n = 1..N of the
// driving frequency w (stopping where n*w + f passes Nyquist), the bins with frequency in
// [n*w - f, n*w + f] contribute max(Z)/mean(Z); S is their sum. A window whose bins are all zero
// contributes 1 (a flat spectrum: its maximum equals its mean). mu is the mean ground speed: the net
// planar displacement between the first and last sample after the settle time, divided by the time
// between them. R = (1 - alpha)*mu + alpha*S and C = -R.
//
// Details the paper leaves open, fixed here (and matched by tests/golden/make_cost_golden.py):
// - "After the settle time" means from the first sample whose recorded t_s >= settle_s to the end of the
//   trace (the trace is time-ordered); the FFT uses all of those samples, bins 0..n/2 at k * fs / n Hz with
//   fs = sample_rate_hz. Window edges are inclusive.
// - Errors are values (Status); nothing here throws or asserts on bad input. All functions are pure and
//   may be called from any thread.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "gait/status.h"
#include "gait/trace.h"

namespace gaitopt {

// What multiplies the settled, mean-removed height before its FFT. kNone is the paper's plain FFT (a
// rectangular window): each window's mean then holds the leakage of the jump between the first and last
// sample, so S depends on the height at the instants the trial starts and stops being scored. kHann is the
// periodic Hann window w_j = (1 - cos(2 pi j / n)) / 2, j = 0..n-1 (scipy.signal.windows.hann(n, sym=False)),
// which brings both ends to zero.
enum class Taper { kNone, kHann };

// "none" / "hann", and back; nullopt for any other name.
std::optional<Taper> TaperFromName(const std::string& name);
const char* TaperName(Taper taper);

struct CostSettings {
  double alpha = 0.5;      // trade-off between speed (0) and harmonic structure (1), in [0, 1]
  int harmonics = 10;      // N, in [1, 50]
  double window_hz = 1.0;  // f, in (0, driving frequency)
  double settle_s = 2.0;   // samples before this time are ignored, in [0, duration)
  Taper taper = Taper::kNone;
  // kHeightSources: what a study scores S from, the trace's heights ("mocap") or an IMU ("imu",
  // ScoreImuTrial). The functions here do not read it; the server picks the function by it.
  std::string height_source = "mocap";

  // True when every field is in range for a gait at frequency_hz; otherwise *why names the field.
  bool Valid(double frequency_hz, std::string* why) const;
};

struct GaitMetrics {
  double harmonic_score = 0.0;  // S (eq. 2)
  double speed_mps = 0.0;       // mu
  double reward = 0.0;          // R (eq. 3)
  double cost = 0.0;            // C = -R (eq. 4)
  int harmonics_used = 0;       // how many harmonics fitted below Nyquist
};

// One harmonic's window of eq. 2: the bins in [low_hz, high_hz] around n * frequency, their maximum and
// mean magnitude, and the term max/mean it adds to S (1 for a window of zeros).
struct HarmonicWindow {
  int n = 0;
  double low_hz = 0.0;
  double high_hz = 0.0;
  double peak = 0.0;
  double mean = 0.0;
  double contribution = 0.0;
};

// What S is computed from: Z at bins k * bin_hz (k = 0..n/2) of the settled samples, and each window used.
struct HeightSpectrum {
  double bin_hz = 0.0;
  std::vector<double> magnitude;
  std::vector<HarmonicWindow> windows;
  std::size_t first_settled = 0;  // index of the first sample at or after settle_s
};

// The height spectrum and harmonic windows of a trace, with the same checks and failures as ScoreTrace
// (which scores exactly this spectrum). For plots of the cost (the paper's Figs. 3 and 5).
Result<HeightSpectrum> SpectrumOfTrace(const Trace& trace, double frequency_hz, const CostSettings& settings);

// The height spectrum of eq. 2 from the body's vertical acceleration instead of its height (an on-board IMU,
// imu.h): accel_z[i] in m/s^2, world frame, gravity removed, sampled at t_s[i] (time-ordered, uniform at
// sample_rate_hz). Z_k = |FFT(a - mean a)|_k / (2 pi k fs / n)^2 for k >= 1 and Z_0 = 0: the spectrum of the
// height whose second derivative a is (Z(w) = -A(w) / w^2), but for its mean, which no window sees. Computed
// in the frequency domain rather than by integrating twice: every window of S lies at least w - f above
// 0 Hz, where dividing by w^2 is well conditioned, while a double integral turns an accelerometer's bias
// into a drift growing as t^2 whose removal (a high-pass filter, per-stride detrending) changes |Z| in the
// lower windows; here a constant bias falls in bin 0 and a slowly wandering one in bins below the first
// window. The same settle time, windows, checks and failures as SpectrumOfTrace.
Result<HeightSpectrum> SpectrumOfAcceleration(const std::vector<double>& t_s, const std::vector<double>& accel_z,
                                              double sample_rate_hz, double frequency_hz, const CostSettings& settings);
// S (eq. 2) of that spectrum.
Result<double> HarmonicScoreOfAcceleration(const std::vector<double>& t_s, const std::vector<double>& accel_z,
                                           double sample_rate_hz, double frequency_hz, const CostSettings& settings);

// Scores a trace of a gait driven at frequency_hz. Fails with a reason when the trace is empty, has
// mismatched lengths, non-finite samples, too few samples after settle_s, or no FFT bin in a window.
// Also fails when frequency_hz or sample_rate_hz is not positive and finite, the settings are not
// Valid(frequency_hz), fewer than 16 samples remain after settle_s, even the first harmonic window passes
// Nyquist (no harmonic could be scored), or t_s does not advance between the first settled and last sample.
Result<GaitMetrics> ScoreTrace(const Trace& trace, double frequency_hz, const CostSettings& settings);

// Net planar distance travelled over the whole trace (first to last sample, settle time not applied), m;
// 0 for an empty trace. Does not validate the trace.
double DistanceTravelled(const Trace& trace);

// The cost of a trial scored from an IMU: S from imu's vertical acceleration (SpectrumOfAcceleration, with
// the settings' taper and windows) and mu from the planar track (track's t_s, x_m, y_m; z_m, if any, is
// not read), the settle time applied to each on its own clock. Fails, naming the problem, as ScoreTrace
// and SpectrumOfAcceleration do, and on an IMU whose rate or times do not match its samples.
Result<GaitMetrics> ScoreImuTrial(const Trace& track, const ImuTrace& imu, double frequency_hz, const CostSettings& settings);

// The metrics of a trial whose speed an operator measured (speed source "operator"): mu = distance_m /
// (duration_s - settle_s), the distance between floor marks made at the settle time and at the end of the
// gait, with R and C recomputed from it; S is metrics' own. Fails, naming the input, when the distance is
// not finite and non-negative or the settings leave no time after the settle time.
Result<GaitMetrics> WithOperatorSpeed(const GaitMetrics& metrics, double distance_m, double duration_s,
                                      const CostSettings& settings);

// Specific resistance eps = E / (m g d); nullopt when the distance is under 1 cm or inputs are not
// positive and finite.
std::optional<double> SpecificResistance(double energy_j, double mass_kg, double distance_m);

inline constexpr double kGravity = 9.81;  // m/s^2

}  // namespace gaitopt
