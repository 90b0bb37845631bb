#include "gait/cost.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <numbers>
#include <numeric>
#include <sstream>
#include <vector>

#include <unsupported/Eigen/FFT>

namespace gaitopt {
namespace {

// Below this many samples after the settle time the spectrum has too few bins to say anything.
constexpr std::size_t kMinSettledSamples = 16;
// Distances under 1 cm are within motion-capture noise, so eps = E/(m g d) would be meaningless.
constexpr double kMinResistanceDistance_m = 0.01;

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

template <typename... Parts>
std::string Message(const Parts&... parts) {
  std::ostringstream out;
  out.precision(10);
  (out << ... << parts);
  return out.str();
}

// The first non-finite entry of `samples`, reported by name and index so a bad capture can be found.
Status CheckFinite(const std::vector<double>& samples, const char* name) {
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!std::isfinite(samples[i])) {
      return Status::InvalidArgument(Message("trace ", name, "[", i, "] is not finite (", samples[i], ")"));
    }
  }
  return Status::Ok();
}

Status CheckTrace(const Trace& trace) {
  if (!std::isfinite(trace.sample_rate_hz) || trace.sample_rate_hz <= 0.0)
    return Status::InvalidArgument(Message("trace sample_rate_hz must be positive and finite, got ", trace.sample_rate_hz));
  const std::size_t count = trace.t_s.size();
  if (count == 0) return Status::InvalidArgument("trace is empty");
  if (trace.z_m.size() != count || trace.x_m.size() != count || trace.y_m.size() != count) {
    return Status::InvalidArgument(Message("trace vectors have different lengths: t_s ", count, ", z_m ", trace.z_m.size(),
                                 ", x_m ", trace.x_m.size(), ", y_m ", trace.y_m.size()));
  }
  for (const auto& [samples, name] : {std::pair{&trace.t_s, "t_s"}, std::pair{&trace.z_m, "z_m"},
                                      std::pair{&trace.x_m, "x_m"}, std::pair{&trace.y_m, "y_m"}}) {
    if (Status status = CheckFinite(*samples, name); !status.ok()) return status;
  }
  return Status::Ok();
}

// The settle time is judged on the recorded t_s values, not on index * sample period, so a capture
// that starts late or has a timestamp offset still drops the right samples. The trace is time-ordered.
std::size_t FirstSettledIndex(const Trace& trace, double settle_s) {
  const auto first = std::find_if(trace.t_s.begin(), trace.t_s.end(), [&](double t) { return t >= settle_s; });
  return static_cast<std::size_t>(first - trace.t_s.begin());
}

// Z = |FFT(taper * (z - mean z))| (eq. 2), bins 0..n/2; bin k lies at k * fs / n Hz. The mean is removed
// so the DC bin does not dominate; the windows never reach bin 0 anyway because f < w. Eigen's FFT is
// used rather than a hand-written transform; the Hann taper is four lines and no Debian C++ library
// offers it on its own.
std::vector<double> MagnitudeSpectrum(const std::vector<double>& z_m, std::size_t first, Taper taper) {
  std::vector<double> centred(z_m.begin() + static_cast<std::ptrdiff_t>(first), z_m.end());
  const double mean = std::accumulate(centred.begin(), centred.end(), 0.0) / static_cast<double>(centred.size());
  for (double& z : centred) z -= mean;
  if (taper == Taper::kHann) {
    const double n = static_cast<double>(centred.size());
    for (std::size_t j = 0; j < centred.size(); ++j)
      centred[j] *= 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(j) / n));
  }

  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, centred);

  std::vector<double> magnitude(spectrum.size());
  std::transform(spectrum.begin(), spectrum.end(), magnitude.begin(), [](const auto& c) { return std::abs(c); });
  return magnitude;
}

// One term of eq. 2: max over mean of Z on the closed window [low_hz, high_hz]. A window of zeros is a
// flat spectrum, whose maximum equals its mean, so it contributes 1 rather than 0/0.
Result<HarmonicWindow> Window(const std::vector<double>& magnitude, std::size_t sample_count, double fs, int n,
                              double low_hz, double high_hz) {
  HarmonicWindow window{n, low_hz, high_hz, 0.0, 0.0, 0.0};
  double sum = 0.0;
  std::size_t bins = 0;
  for (std::size_t k = 0; k < magnitude.size(); ++k) {
    const double at_hz = static_cast<double>(k) * fs / static_cast<double>(sample_count);
    if (at_hz < low_hz || at_hz > high_hz) continue;
    window.peak = std::max(window.peak, magnitude[k]);
    sum += magnitude[k];
    ++bins;
  }
  if (bins == 0) {
    return Status::InvalidArgument(Message("trace too short for window_hz: no FFT bin in [", low_hz, ", ", high_hz,
                                 "] Hz (bin spacing ", fs / static_cast<double>(sample_count), " Hz)"));
  }
  window.mean = sum / static_cast<double>(bins);
  window.contribution = sum == 0.0 ? 1.0 : window.peak / window.mean;
  return window;
}

// The windows of S (eq. 2), harmonics n = 1..N whose window [n*w - f, n*w + f] lies below Nyquist.
Result<std::vector<HarmonicWindow>> HarmonicWindows(const std::vector<double>& magnitude, std::size_t sample_count,
                                                    double fs, double frequency_hz, const CostSettings& settings) {
  const double nyquist_hz = fs / 2.0;
  std::vector<HarmonicWindow> windows;
  for (int n = 1; n <= settings.harmonics; ++n) {
    const double centre_hz = n * frequency_hz;
    if (centre_hz + settings.window_hz > nyquist_hz) break;
    Result<HarmonicWindow> window =
        Window(magnitude, sample_count, fs, n, centre_hz - settings.window_hz, centre_hz + settings.window_hz);
    if (!window.ok()) return window.status();
    windows.push_back(*window);
  }
  if (windows.empty()) {
    return Status::InvalidArgument(Message("sample_rate_hz ", fs, " too low: the first harmonic window reaches ",
                                 frequency_hz + settings.window_hz, " Hz, above Nyquist ", nyquist_hz, " Hz"));
  }
  return windows;
}

// mu of eq. 3: net planar displacement over elapsed time, so a gait that wanders sideways or turns
// back is not credited with the path length it covered.
Result<double> MeanGroundSpeed(const Trace& trace, std::size_t first) {
  const std::size_t last = trace.t_s.size() - 1;
  const double elapsed_s = trace.t_s[last] - trace.t_s[first];
  if (!(elapsed_s > 0.0)) {
    return Status::InvalidArgument(Message("trace t_s must increase: t_s[", first, "] = ", trace.t_s[first], " but t_s[",
                                 last, "] = ", trace.t_s[last]));
  }
  const double dx = trace.x_m[last] - trace.x_m[first];
  const double dy = trace.y_m[last] - trace.y_m[first];
  return std::hypot(dx, dy) / elapsed_s;
}

// S of the spectrum's windows, mu, and eqs. 3-4 (the paper prints H for S).
GaitMetrics Metrics(const HeightSpectrum& spectrum, double speed_mps, const CostSettings& settings) {
  GaitMetrics metrics;
  for (const HarmonicWindow& window : spectrum.windows) metrics.harmonic_score += window.contribution;
  metrics.harmonics_used = static_cast<int>(spectrum.windows.size());
  metrics.speed_mps = speed_mps;
  metrics.reward = (1.0 - settings.alpha) * metrics.speed_mps + settings.alpha * metrics.harmonic_score;
  metrics.cost = -metrics.reward;
  return metrics;
}

}  // namespace

std::optional<Taper> TaperFromName(const std::string& name) {
  if (name == "none") return Taper::kNone;
  if (name == "hann") return Taper::kHann;
  return std::nullopt;
}

const char* TaperName(Taper taper) { return taper == Taper::kHann ? "hann" : "none"; }

bool CostSettings::Valid(double frequency_hz, std::string* why) const {
  if (!std::isfinite(alpha) || alpha < 0.0 || alpha > 1.0)
    return Fail(why, Message("alpha must be in [0, 1], got ", alpha));
  if (harmonics < 1 || harmonics > 50) return Fail(why, Message("harmonics must be in [1, 50], got ", harmonics));
  // The paper requires f strictly below w so that neighbouring harmonic windows never cover the same peak.
  if (!std::isfinite(window_hz) || window_hz <= 0.0 || !(window_hz < frequency_hz)) {
    return Fail(why, Message("window_hz must be in (0, driving frequency ", frequency_hz, " Hz), got ", window_hz));
  }
  if (!std::isfinite(settle_s) || settle_s < 0.0)
    return Fail(why, Message("settle_s must be finite and >= 0, got ", settle_s));
  if (!IsHeightSource(height_source))
    return Fail(why, "height_source must be one of mocap, imu; got '" + height_source + "'");
  return true;
}

Result<HeightSpectrum> SpectrumOfTrace(const Trace& trace, double frequency_hz, const CostSettings& settings) {
  if (!std::isfinite(frequency_hz) || frequency_hz <= 0.0)
    return Status::InvalidArgument(Message("frequency_hz must be positive and finite, got ", frequency_hz));
  if (std::string why; !settings.Valid(frequency_hz, &why)) return Status::InvalidArgument("cost settings: " + why);
  if (Status status = CheckTrace(trace); !status.ok()) return status;

  HeightSpectrum spectrum;
  spectrum.first_settled = FirstSettledIndex(trace, settings.settle_s);
  const std::size_t settled = trace.t_s.size() - spectrum.first_settled;
  if (settled < kMinSettledSamples) {
    return Status::InvalidArgument(Message("trace too short: ", settled, " samples at or after settle_s = ", settings.settle_s,
                                 " s, need at least ", kMinSettledSamples));
  }
  spectrum.bin_hz = trace.sample_rate_hz / static_cast<double>(settled);
  spectrum.magnitude = MagnitudeSpectrum(trace.z_m, spectrum.first_settled, settings.taper);
  Result<std::vector<HarmonicWindow>> windows =
      HarmonicWindows(spectrum.magnitude, settled, trace.sample_rate_hz, frequency_hz, settings);
  if (!windows.ok()) return windows.status();
  spectrum.windows = std::move(windows).value();
  return spectrum;
}

Result<HeightSpectrum> SpectrumOfAcceleration(const std::vector<double>& t_s, const std::vector<double>& accel_z,
                                              double sample_rate_hz, double frequency_hz, const CostSettings& settings) {
  if (!std::isfinite(frequency_hz) || frequency_hz <= 0.0)
    return Status::InvalidArgument(Message("frequency_hz must be positive and finite, got ", frequency_hz));
  if (std::string why; !settings.Valid(frequency_hz, &why)) return Status::InvalidArgument("cost settings: " + why);
  if (!std::isfinite(sample_rate_hz) || sample_rate_hz <= 0.0)
    return Status::InvalidArgument(Message("IMU sample_rate_hz must be positive and finite, got ", sample_rate_hz));
  if (t_s.empty()) return Status::InvalidArgument("IMU trace is empty");
  if (accel_z.size() != t_s.size())
    return Status::InvalidArgument(Message("IMU trace vectors have different lengths: t_s ", t_s.size(), ", accel_z ", accel_z.size()));
  if (Status status = CheckFinite(t_s, "t_s"); !status.ok()) return status;
  if (Status status = CheckFinite(accel_z, "accel_z"); !status.ok()) return status;

  HeightSpectrum spectrum;
  const auto first = std::find_if(t_s.begin(), t_s.end(), [&](double t) { return t >= settings.settle_s; });
  spectrum.first_settled = static_cast<std::size_t>(first - t_s.begin());
  const std::size_t settled = t_s.size() - spectrum.first_settled;
  if (settled < kMinSettledSamples) {
    return Status::InvalidArgument(Message("IMU trace too short: ", settled, " samples at or after settle_s = ",
                                           settings.settle_s, " s, need at least ", kMinSettledSamples));
  }
  spectrum.bin_hz = sample_rate_hz / static_cast<double>(settled);
  spectrum.magnitude = MagnitudeSpectrum(accel_z, spectrum.first_settled, settings.taper);
  spectrum.magnitude[0] = 0.0;
  for (std::size_t k = 1; k < spectrum.magnitude.size(); ++k) {
    const double omega = 2.0 * std::numbers::pi * static_cast<double>(k) * spectrum.bin_hz;
    spectrum.magnitude[k] /= omega * omega;
  }
  Result<std::vector<HarmonicWindow>> windows =
      HarmonicWindows(spectrum.magnitude, settled, sample_rate_hz, frequency_hz, settings);
  if (!windows.ok()) return windows.status();
  spectrum.windows = std::move(windows).value();
  return spectrum;
}

Result<double> HarmonicScoreOfAcceleration(const std::vector<double>& t_s, const std::vector<double>& accel_z,
                                           double sample_rate_hz, double frequency_hz, const CostSettings& settings) {
  Result<HeightSpectrum> spectrum = SpectrumOfAcceleration(t_s, accel_z, sample_rate_hz, frequency_hz, settings);
  if (!spectrum.ok()) return spectrum.status();
  double score = 0.0;
  for (const HarmonicWindow& window : spectrum->windows) score += window.contribution;
  return score;
}

Result<GaitMetrics> ScoreTrace(const Trace& trace, double frequency_hz, const CostSettings& settings) {
  Result<HeightSpectrum> spectrum = SpectrumOfTrace(trace, frequency_hz, settings);
  if (!spectrum.ok()) return spectrum.status();
  Result<double> speed = MeanGroundSpeed(trace, spectrum->first_settled);
  if (!speed.ok()) return speed.status();
  return Metrics(*spectrum, *speed, settings);
}

Result<GaitMetrics> ScoreImuTrial(const Trace& track, const ImuTrace& imu, double frequency_hz, const CostSettings& settings) {
  // The track: as CheckTrace, without heights.
  if (!std::isfinite(track.sample_rate_hz) || track.sample_rate_hz <= 0.0)
    return Status::InvalidArgument(Message("trace sample_rate_hz must be positive and finite, got ", track.sample_rate_hz));
  if (track.t_s.empty()) return Status::InvalidArgument("trace is empty");
  if (track.x_m.size() != track.t_s.size() || track.y_m.size() != track.t_s.size())
    return Status::InvalidArgument(Message("trace vectors have different lengths: t_s ", track.t_s.size(), ", x_m ",
                                           track.x_m.size(), ", y_m ", track.y_m.size()));
  for (const auto& [samples, name] : {std::pair{&track.t_s, "t_s"}, std::pair{&track.x_m, "x_m"}, std::pair{&track.y_m, "y_m"}})
    if (Status status = CheckFinite(*samples, name); !status.ok()) return status;
  Result<HeightSpectrum> spectrum = SpectrumOfAcceleration(imu.t_s, imu.accel_z_mps2, imu.sample_rate_hz, frequency_hz, settings);
  if (!spectrum.ok()) return spectrum.status();
  // The spectrum's bins assume the stated rate: the readings' times must agree with it (1 % and two samples).
  const double span = imu.t_s.back() - imu.t_s.front(), expected = static_cast<double>(imu.t_s.size() - 1) / imu.sample_rate_hz;
  if (!(std::abs(span - expected) <= 0.01 * expected + 2.0 / imu.sample_rate_hz))
    return Status::InvalidArgument(Message("IMU t_s spans ", span, " s but ", imu.t_s.size(), " samples at ",
                                           imu.sample_rate_hz, " Hz span ", expected, " s: a wrong rate or clock"));
  const std::size_t first = FirstSettledIndex(track, settings.settle_s);
  if (first >= track.t_s.size()) return Status::InvalidArgument("trace has no sample at or after settle_s");
  Result<double> speed = MeanGroundSpeed(track, first);
  if (!speed.ok()) return speed.status();
  return Metrics(*spectrum, *speed, settings);
}

Result<GaitMetrics> WithOperatorSpeed(const GaitMetrics& metrics, double distance_m, double duration_s,
                                      const CostSettings& settings) {
  if (!std::isfinite(distance_m) || distance_m < 0.0)
    return Status::InvalidArgument(Message("the operator's distance must be finite and >= 0 m, got ", distance_m));
  const double span_s = duration_s - settings.settle_s;
  if (!std::isfinite(span_s) || span_s <= 0.0)
    return Status::InvalidArgument(Message("no time between settle_s ", settings.settle_s, " s and the trial's end ",
                                           duration_s, " s"));
  GaitMetrics measured = metrics;
  measured.speed_mps = distance_m / span_s;
  measured.reward = (1.0 - settings.alpha) * measured.speed_mps + settings.alpha * measured.harmonic_score;
  measured.cost = -measured.reward;
  return measured;
}

double DistanceTravelled(const Trace& trace) {
  if (trace.x_m.empty() || trace.y_m.empty()) return 0.0;
  return std::hypot(trace.x_m.back() - trace.x_m.front(), trace.y_m.back() - trace.y_m.front());
}

std::optional<double> SpecificResistance(double energy_j, double mass_kg, double distance_m) {
  for (double input : {energy_j, mass_kg, distance_m}) {
    if (!std::isfinite(input) || input <= 0.0) return std::nullopt;
  }
  if (distance_m < kMinResistanceDistance_m) return std::nullopt;
  return energy_j / (mass_kg * kGravity * distance_m);
}

}  // namespace gaitopt
