// imu_landscape: does the height spectrum from an on-board IMU rank gaits as the true height's does? Over a
// grid of bound gaits (by default compare's study grid: duty 0.2-0.8 x 13, sweep 0.3-2.5 rad x 12, offset
// -1..1 rad x 11), each trial is run once on the model, recorded at the IMU's rate; S (eq. 2) is computed
// from the noise-free height decimated to the motion-capture rate (what a mocap study scores, without its
// noise) and from the simulated IMU (sim-agent/imu_model.h: noise, bias, attitude error) in the frequency
// domain (SpectrumOfAcceleration). Prints one JSON object: the Spearman rank correlation of the two S over
// the gaits and of the two costs (the speed term from the true track in both), and how the true top 10 gaits
// by cost rank under the IMU. --method chooses how S is made from the IMU: "spectral" (the product's,
// SpectrumOfAcceleration), "acceleration" (S of |A| itself: each window scaled by one constant), "integrate"
// (twice by the trapezoid rule, then the mocap cost's S), "integrate-detrend" (the same after removing
// the least-squares quadratic over the settled samples) and "integrate-highpass" (after a zero-phase
// Butterworth high-pass at --highpass Hz), "ends-true" (spectral plus the plain FFT's wrap-around terms
// from the true heights at the window's ends, which no IMU gives: what those ends decide) and "shortened"
// (no IMU: the true height's S on the trial stopped --shorten s early, against the whole trial's). --taper
// hann scores both S with the cost's Hann taper; --imu-position X,Z puts the IMU off the body centre and
// --lever-arm compensates it; docs/RESULTS.md "Cost from an IMU" compares them.
// Progress on stderr. Run with --help for the options.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <numeric>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <unsupported/Eigen/FFT>
#include <complex>
#include <nlohmann/json.hpp>

#include "gait/buehler_clock.h"
#include "gait/cost.h"
#include "sim-agent/imu_model.h"
#include "sim-agent/model_file.h"
#include "sim-agent/qrhex_model.h"

namespace {

using Json = nlohmann::ordered_json;

std::vector<double> Steps(double low, double high, int count) {
  std::vector<double> values;
  for (int i = 0; i < count; ++i) values.push_back(count == 1 ? low : low + (high - low) * i / (count - 1));
  return values;
}

// Ranks 1..n, ties sharing their mean rank.
std::vector<double> Ranks(const std::vector<double>& values) {
  std::vector<std::size_t> order(values.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  std::vector<double> ranks(values.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && values[order[j + 1]] == values[order[i]]) ++j;
    for (std::size_t k = i; k <= j; ++k) ranks[order[k]] = 0.5 * static_cast<double>(i + j) + 1.0;
    i = j + 1;
  }
  return ranks;
}

// Spearman's rho: Pearson's correlation of the ranks (a few lines; no Debian C++ library offers it).
double Spearman(const std::vector<double>& a, const std::vector<double>& b) {
  const std::vector<double> ra = Ranks(a), rb = Ranks(b);
  const double n = static_cast<double>(ra.size());
  const double ma = std::accumulate(ra.begin(), ra.end(), 0.0) / n, mb = std::accumulate(rb.begin(), rb.end(), 0.0) / n;
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (std::size_t i = 0; i < ra.size(); ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

}  // namespace

int main(int argc, char** argv) {
  double frequency_hz = 3.4, duration_s = 30.0, imu_rate_hz = 500.0, mocap_rate_hz = 100.0;
  int duty_steps = 13, sweep_steps = 12, offset_steps = 11;
  std::uint64_t seed = 1;
  std::string model_file, method = "spectral";
  double highpass_hz = 0.5, shorten_s = 0.1;
  gaitopt::sim::ImuNoise noise;
  gaitopt::CostSettings cost;
  CLI::App app{"imu_landscape: the IMU's height spectrum against the true height's over a grid of bound gaits on the "
               "simulated QRHex; prints JSON."};
  app.add_option("--frequency", frequency_hz, "driving frequency, Hz (default 3.4)");
  app.add_option("--duration", duration_s, "trial length, s (default 30)");
  app.add_option("--imu-rate", imu_rate_hz, "IMU sample rate, Hz: a multiple of --mocap-rate (default 500)");
  app.add_option("--mocap-rate", mocap_rate_hz, "rate of the true height's S, Hz (default 100)");
  app.add_option("--duty-steps", duty_steps, "grid steps of duty 0.2-0.8 (default 13)");
  app.add_option("--sweep-steps", sweep_steps, "grid steps of sweep 0.3-2.5 rad (default 12)");
  app.add_option("--offset-steps", offset_steps, "grid steps of offset -1..1 rad (default 11)");
  app.add_option("--seed", seed, "IMU noise seed; gait i uses seed + i (default 1)");
  app.add_option("--model", model_file, "model JSON file (default: the compiled defaults)");
  app.add_option("--noise-density", noise.accel_noise_density, "accelerometer white noise, m/s^2/sqrt(Hz)");
  app.add_option("--bias-sd", noise.accel_bias_sd, "turn-on bias per axis, m/s^2");
  app.add_option("--bias-walk", noise.accel_bias_walk, "bias random walk, m/s^2/sqrt(s)");
  app.add_option("--attitude-offset", noise.attitude_offset_sd_rad, "attitude error held over a trial, rad");
  app.add_option("--attitude-noise", noise.attitude_noise_sd_rad, "attitude error per sample, rad");
  app.add_option("--highpass", highpass_hz, "integrate-highpass: the cut-off, Hz (default 0.5)");
  app.add_option("--method", method,
                 "spectral | acceleration | integrate | integrate-detrend | integrate-highpass | ends-true | shortened "
                 "(default spectral)");
  app.add_option("--shorten", shorten_s, "shortened: seconds cut from the end of the trial (default 0.1)");
  gaitopt::sim::ImuMount mount;
  bool lever_arm = false;
  app.add_option_function<std::vector<double>>(
         "--imu-position", [&mount](const std::vector<double>& at) { mount = {at[0], at[1]}; },
         "where the IMU sits: X,Z m from the body centre, body frame (default 0,0)")
      ->expected(2)->delimiter(',')->check(CLI::Range(-0.5, 0.5));
  app.add_flag("--lever-arm", lever_arm, "move the IMU's readings to the body centre with its gyroscope (the robot's "
                                         "imu.lever_arm_m)");
  std::string taper = "none";
  app.add_option("--taper", taper, "cost taper of both S: none (the paper's plain FFT) | hann (default none)");
  CLI11_PARSE(app, argc, argv);
  if (auto known = gaitopt::TaperFromName(taper)) {
    cost.taper = *known;
  } else {
    std::cerr << "imu_landscape: --taper must be none or hann, got '" << taper << "'\n";
    return 2;
  }
  const double decimation = imu_rate_hz / mocap_rate_hz;
  if (!(decimation >= 1.0) || std::abs(decimation - std::round(decimation)) > 1e-9) {
    std::cerr << "imu_landscape: --imu-rate must be a whole multiple of --mocap-rate\n";
    return 2;
  }
  if (std::string why; !noise.Valid(&why)) {
    std::cerr << "imu_landscape: " << why << "\n";
    return 2;
  }
  gaitopt::sim::ModelParams params;
  if (!model_file.empty()) {
    auto loaded = gaitopt::sim::LoadModelFile(model_file);
    if (!loaded.ok()) {
      std::cerr << "imu_landscape: " << loaded.message() << "\n";
      return 1;
    }
    params = *loaded;
  }
  std::vector<gaitopt::BuehlerGait> gaits;
  for (double duty : Steps(0.2, 0.8, duty_steps))
    for (double sweep : Steps(0.3, 2.5, sweep_steps))
      for (double offset : Steps(-1.0, 1.0, offset_steps)) gaits.push_back(gaitopt::BoundGait(frequency_hz, duty, sweep, offset));

  std::vector<double> s_true, s_imu, cost_true, cost_imu;
  int failed = 0;
  const auto stride = static_cast<std::size_t>(std::lround(decimation));
  for (std::size_t i = 0; i < gaits.size(); ++i) {
    if (i % 50 == 0) std::fprintf(stderr, "\rimu_landscape: gait %zu/%zu", i, gaits.size());
    gaitopt::sim::QrhexModel model(params);
    auto record = model.Run({gaits[i], duration_s, imu_rate_hz});
    if (!record.ok()) {
      ++failed;
      continue;
    }
    auto captured = gaitopt::sim::CaptureOf(record->trace, mocap_rate_hz);
    if (!captured.ok()) {
      ++failed;
      continue;
    }
    const gaitopt::Trace& mocap = *captured;
    auto truth = gaitopt::ScoreTrace(mocap, frequency_hz, cost);
    auto imu = gaitopt::sim::SimulateImu(record->trace, record->pitch_rad, noise, seed + i, mount);
    if (!truth.ok() || !imu.ok()) {
      ++failed;
      continue;
    }
    auto accel = gaitopt::sim::VerticalAccelerations(
        *imu, lever_arm ? gaitopt::sim::LeverArmToCentre(mount) : gaitopt::Vector3{});
    std::vector<double> t_s;
    for (const auto& sample : *imu) t_s.push_back(sample.t_s);
    gaitopt::Result<double> score = accel.status();
    if (accel.ok() && method == "acceleration") {
      // S of the acceleration's own spectrum: each window scaled by one constant instead of 1/w^2 per bin.
      gaitopt::Trace as_height;
      as_height.sample_rate_hz = imu_rate_hz;
      as_height.t_s = t_s;
      as_height.z_m = *accel;
      as_height.x_m.assign(t_s.size(), 0.0);
      as_height.y_m.assign(t_s.size(), 0.0);
      auto spectrum = gaitopt::SpectrumOfTrace(as_height, frequency_hz, cost);
      if (spectrum.ok()) {
        double sum = 0.0;
        for (const auto& window : spectrum->windows) sum += window.contribution;
        score = sum;
      } else {
        score = spectrum.status();
      }
    } else if (method == "shortened") {
      // The true height's own S on the same trial stopped --shorten s earlier: how much S depends on where
      // a trial stops (no IMU involved).
      gaitopt::Trace cut = mocap;
      const auto drop = static_cast<std::size_t>(std::lround(shorten_s * mocap_rate_hz));
      const std::size_t keep = cut.t_s.size() > drop ? cut.t_s.size() - drop : 0;
      for (auto* samples : {&cut.t_s, &cut.x_m, &cut.y_m, &cut.z_m}) samples->resize(keep);
      auto scored = gaitopt::ScoreTrace(cut, frequency_hz, cost);
      score = scored.ok() ? gaitopt::Result<double>(scored->harmonic_score) : gaitopt::Result<double>(scored.status());
    } else if (accel.ok() && method == "ends-true") {
      // The plain FFT of the height from the acceleration and the heights at the window's ends. With c the
      // circular second difference of the n settled height samples, FFT(c)_k = -4 sin^2(theta_k / 2) Z_k
      // (theta_k = 2 pi k / n), and c equals h^2 a except at its two wrap-around samples, so
      // Z_k = -A_k / w_k^2 - (z[n-1] - z[-1] + (z[0] - z[n]) e^{i theta_k}) / (4 sin^2(theta_k / 2)).
      // The four heights come from the true track: a robot's IMU cannot give them.
      const double h = 1.0 / imu_rate_hz;
      const auto& z = record->trace.z_m;
      std::size_t first = 0;
      while (first < t_s.size() && t_s[first] < cost.settle_s) ++first;
      const std::size_t n = t_s.size() - first;
      if (first == 0 || n < 16) {
        score = gaitopt::Status::InvalidArgument("ends-true needs samples before settle_s and 16 after");
      } else {
        std::vector<double> a(accel->begin() + static_cast<std::ptrdiff_t>(first), accel->end());
        const double mean = std::accumulate(a.begin(), a.end(), 0.0) / static_cast<double>(n);
        for (double& value : a) value -= mean;
        Eigen::FFT<double> fft;
        fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
        std::vector<std::complex<double>> spectrum;
        fft.fwd(spectrum, a);
        const double after_last = 2.0 * z.back() - z[z.size() - 2];  // z[n], one step past the trace
        const double k1 = z.back() - z[first - 1], k2 = z[first] - after_last;
        std::vector<double> magnitude(spectrum.size(), 0.0);
        for (std::size_t k = 1; k < spectrum.size(); ++k) {
          const double theta = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
          const double omega = theta / h, s = std::sin(theta / 2.0);
          magnitude[k] = std::abs(-spectrum[k] / (omega * omega) - (k1 + k2 * std::polar(1.0, theta)) / (4.0 * s * s));
        }
        double sum = 0.0;
        for (int harmonic = 1; harmonic <= cost.harmonics; ++harmonic) {
          const double low = harmonic * frequency_hz - cost.window_hz, high = harmonic * frequency_hz + cost.window_hz;
          if (high > imu_rate_hz / 2.0) break;
          double peak = 0.0, total = 0.0;
          int bins = 0;
          for (std::size_t k = 0; k < magnitude.size(); ++k) {
            const double at_hz = static_cast<double>(k) * imu_rate_hz / static_cast<double>(n);
            if (at_hz < low || at_hz > high) continue;
            peak = std::max(peak, magnitude[k]);
            total += magnitude[k];
            ++bins;
          }
          sum += total == 0.0 ? 1.0 : peak / (total / bins);
        }
        score = sum;
      }
    } else if (accel.ok() && method == "spectral") {
      score = gaitopt::HarmonicScoreOfAcceleration(t_s, *accel, imu_rate_hz, frequency_hz, cost);
    } else if (accel.ok()) {
      // Integrate twice (trapezoid), remove the least-squares quadratic over the settled part, decimate.
      std::vector<double> v(accel->size(), 0.0), z(accel->size(), 0.0);
      const double h = 1.0 / imu_rate_hz;
      for (std::size_t k = 1; k < accel->size(); ++k) {
        v[k] = v[k - 1] + 0.5 * h * ((*accel)[k] + (*accel)[k - 1]);
        z[k] = z[k - 1] + 0.5 * h * (v[k] + v[k - 1]);
      }
      gaitopt::Trace height;
      height.sample_rate_hz = mocap_rate_hz;
      for (std::size_t k = 0; k < z.size(); k += stride) {
        height.t_s.push_back(t_s[k]);
        height.z_m.push_back(z[k]);
        height.x_m.push_back(record->trace.x_m[k]);
        height.y_m.push_back(0.0);
      }
      if (method == "integrate-highpass") {
        // A second-order Butterworth high-pass at highpass_hz run forwards and backwards (zero phase),
        // after removing the mean and slope.
        const double k = std::tan(std::numbers::pi * highpass_hz / imu_rate_hz), q = std::sqrt(2.0);
        const double norm = 1.0 / (1.0 + k * q + k * k);
        const double b0 = norm, b1 = -2.0 * norm, b2 = norm, a1 = 2.0 * (k * k - 1.0) * norm, a2 = (1.0 - k * q + k * k) * norm;
        const auto pass = [&](std::vector<double>& x) {
          double x1 = x[0], x2 = x[0], y1 = 0.0, y2 = 0.0;
          for (double& value : x) {
            const double y = b0 * value + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1; x1 = value; y2 = y1; y1 = y;
            value = y;
          }
        };
        std::vector<double> filtered = z;
        const double n = static_cast<double>(filtered.size());
        double mt = 0.0, mz = 0.0;
        for (std::size_t j = 0; j < filtered.size(); ++j) { mt += t_s[j] / n; mz += filtered[j] / n; }
        double stz = 0.0, stt = 0.0;
        for (std::size_t j = 0; j < filtered.size(); ++j) { stz += (t_s[j] - mt) * (filtered[j] - mz); stt += (t_s[j] - mt) * (t_s[j] - mt); }
        for (std::size_t j = 0; j < filtered.size(); ++j) filtered[j] -= mz + stz / stt * (t_s[j] - mt);
        pass(filtered);
        std::reverse(filtered.begin(), filtered.end());
        pass(filtered);
        std::reverse(filtered.begin(), filtered.end());
        for (std::size_t j = 0, r = 0; j < filtered.size(); j += stride, ++r) height.z_m[r] = filtered[j];
      }
      if (method == "integrate-detrend") {
        // Quadratic least squares on the samples at or after the settle time.
        Eigen::MatrixXd basis;
        std::vector<std::size_t> rows;
        for (std::size_t k = 0; k < height.t_s.size(); ++k) if (height.t_s[k] >= cost.settle_s) rows.push_back(k);
        basis.resize(static_cast<Eigen::Index>(rows.size()), 3);
        Eigen::VectorXd y(static_cast<Eigen::Index>(rows.size()));
        for (std::size_t r = 0; r < rows.size(); ++r) {
          const double t = height.t_s[rows[r]];
          basis.row(static_cast<Eigen::Index>(r)) << 1.0, t, t * t;
          y(static_cast<Eigen::Index>(r)) = height.z_m[rows[r]];
        }
        const Eigen::Vector3d c = basis.colPivHouseholderQr().solve(y);
        for (std::size_t k = 0; k < height.t_s.size(); ++k) {
          const double t = height.t_s[k];
          height.z_m[k] -= c(0) + c(1) * t + c(2) * t * t;
        }
      }
      auto scored = gaitopt::ScoreTrace(height, frequency_hz, cost);
      score = scored.ok() ? gaitopt::Result<double>(scored->harmonic_score) : gaitopt::Result<double>(scored.status());
    }
    if (!score.ok()) {
      ++failed;
      continue;
    }
    s_true.push_back(truth->harmonic_score);
    s_imu.push_back(*score);
    cost_true.push_back(truth->cost);
    cost_imu.push_back(-((1.0 - cost.alpha) * truth->speed_mps + cost.alpha * *score));
  }
  std::fprintf(stderr, "\rimu_landscape: %zu gaits, %d failed\n", gaits.size(), failed);
  if (s_true.size() < 10) {
    std::cerr << "imu_landscape: fewer than 10 gaits scored\n";
    return 1;
  }
  // The true top 10 by cost, and where the IMU's cost ranks them (1 = best).
  const std::vector<double> true_rank = Ranks(cost_true), imu_rank = Ranks(cost_imu);
  std::vector<std::size_t> order(cost_true.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost_true[a] < cost_true[b]; });
  Json top = Json::array();
  int in_imu_top10 = 0;
  double rank_error = 0.0;
  for (std::size_t k = 0; k < 10; ++k) {
    const std::size_t g = order[k];
    top.push_back({{"true_rank", true_rank[g]}, {"imu_rank", imu_rank[g]}, {"cost_true", cost_true[g]}, {"cost_imu", cost_imu[g]}});
    if (imu_rank[g] <= 10.0) ++in_imu_top10;
    rank_error += std::abs(imu_rank[g] - true_rank[g]);
  }
  Json out = {{"gaits", s_true.size()},
              {"failed", failed},
              {"imu_rate_hz", imu_rate_hz},
              {"mocap_rate_hz", mocap_rate_hz},
              {"noise", {{"accel_noise_density", noise.accel_noise_density}, {"accel_bias_sd", noise.accel_bias_sd},
                         {"accel_bias_walk", noise.accel_bias_walk}, {"attitude_offset_sd_rad", noise.attitude_offset_sd_rad},
                         {"attitude_noise_sd_rad", noise.attitude_noise_sd_rad}}},
              {"method", method},
              {"taper", gaitopt::TaperName(cost.taper)},
              {"imu_position_m", {mount.x_m, mount.z_m}},
              {"lever_arm", lever_arm},
              {"spearman_harmonic_score", Spearman(s_true, s_imu)},
              {"spearman_cost", Spearman(cost_true, cost_imu)},
              {"top10_in_imu_top10", in_imu_top10},
              {"top10_mean_rank_error", rank_error / 10.0},
              {"top10", top}};
  std::cout << out.dump(1) << "\n";
  return 0;
}
