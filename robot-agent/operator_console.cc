#include "robot-agent/operator_console.h"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>

#include "gait/cost.h"

namespace gaitopt::robot {
namespace {

std::string Trim(const std::string& text) {
  const auto begin = text.find_first_not_of(" \t\r");
  if (begin == std::string::npos) return "";
  return text.substr(begin, text.find_last_not_of(" \t\r") - begin + 1);
}

std::string PresetOf(const BuehlerGait& gait) {
  for (const GaitPreset preset : {GaitPreset::kBound, GaitPreset::kTrot, GaitPreset::kPronk}) {
    const auto phases = PresetLegPhases(preset);
    bool same = true;
    for (int leg = 0; leg < kLegCount; ++leg) same = same && std::abs(phases[leg] - gait.leg_phase_rad[leg]) < 1e-6;
    if (same) return GaitPresetName(preset);
  }
  return "custom phases";
}

}  // namespace

std::optional<std::string> FdLineSource::ReadLine(const std::atomic<bool>& stop) {
  for (;;) {
    if (const auto newline = buffer_.find('\n'); newline != std::string::npos) {
      std::string line = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      return line;
    }
    if (eof_) {
      if (buffer_.empty()) return std::nullopt;
      std::string line;
      line.swap(buffer_);
      return line;
    }
    if (stop.load()) return std::nullopt;
    pollfd ready{fd_, POLLIN, 0};
    const int polled = poll(&ready, 1, 100);
    if (polled < 0 && errno != EINTR) return std::nullopt;
    if (polled <= 0) continue;
    char chunk[512];
    const ssize_t got = read(fd_, chunk, sizeof chunk);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) eof_ = true;
    else buffer_.append(chunk, static_cast<std::size_t>(got));
  }
}

std::string DescribeTrial(const TrialRequest& request) {
  const BuehlerGait& g = request.gait;
  char text[400];
  std::snprintf(text, sizeof text,
                "trial %llu: %s, f %.4g Hz, duty %.4g, sweep %.4g rad, offset %.4g rad, leg phases "
                "[%.3g, %.3g, %.3g, %.3g] rad; %.4g s at %.4g Hz",
                static_cast<unsigned long long>(request.trial_id), PresetOf(g).c_str(), g.frequency_hz, g.duty,
                g.sweep_rad, g.offset_rad, g.leg_phase_rad[0], g.leg_phase_rad[1], g.leg_phase_rad[2],
                g.leg_phase_rad[3], request.duration_s, request.sample_rate_hz);
  return text;
}

PreTrialChoice OperatorConsole::BeforeTrial(const TrialRequest& request, const std::atomic<bool>& stop) {
  *output_ << DescribeTrial(request) << "\n";
  for (;;) {
    *output_ << "[Enter] run, s skip, q quit: " << std::flush;
    const std::optional<std::string> line = input_->ReadLine(stop);
    if (!line) {
      *output_ << "\n(no operator input: quitting)\n";
      return PreTrialChoice::kQuit;
    }
    const std::string answer = Trim(*line);
    if (answer.empty()) return PreTrialChoice::kRun;
    if (answer == "s" || answer == "skip") return PreTrialChoice::kSkip;
    if (answer == "q" || answer == "quit") return PreTrialChoice::kQuit;
    *output_ << "not understood: \"" << answer << "\"\n";
  }
}

void OperatorConsole::ShowOutcome(const TrialOutcome& outcome) {
  const Trace& trace = outcome.trace;
  *output_ << "trial " << OutcomeKindName(outcome.kind);
  if (!trace.z_m.empty()) {
    const double mean_z = std::accumulate(trace.z_m.begin(), trace.z_m.end(), 0.0) / trace.z_m.size();
    char text[200];
    std::snprintf(text, sizeof text, ": %zu samples, %.3f m travelled, mean height %.3f m, loop jitter %.1f us",
                  trace.z_m.size(), DistanceTravelled(trace), mean_z, 1e6 * outcome.timing_jitter_s);
    *output_ << text;
  } else if (!outcome.imu.accel_z_mps2.empty()) {
    const std::vector<double>& a = outcome.imu.accel_z_mps2;
    double square_sum = 0.0;
    for (double v : a) square_sum += v * v;
    char travelled[64] = "no track (the speed is measured on the floor)";
    if (!trace.x_m.empty()) std::snprintf(travelled, sizeof travelled, "%.3f m travelled", DistanceTravelled(trace));
    char text[300];
    std::snprintf(text, sizeof text,
                  ": %zu samples, %s, %zu IMU readings at %.0f Hz, vertical acceleration rms %.2f m/s^2, "
                  "loop jitter %.1f us",
                  trace.t_s.size(), travelled, a.size(), outcome.imu.sample_rate_hz,
                  std::sqrt(square_sum / static_cast<double>(a.size())), 1e6 * outcome.timing_jitter_s);
    *output_ << text;
  }
  if (!outcome.reason.empty()) *output_ << " (" << outcome.reason << ")";
  *output_ << "\n";
}

OperatorVerdict OperatorConsole::AfterTrial(const TrialOutcome& outcome, const std::atomic<bool>& stop) {
  ShowOutcome(outcome);
  for (;;) {
    *output_ << "[Enter] accept, r <reason> reject: " << std::flush;
    const std::optional<std::string> line = input_->ReadLine(stop);
    if (!line) return {true, ""};
    const std::string answer = Trim(*line);
    if (answer.empty() || answer == "a" || answer == "accept") return {true, ""};
    const bool reject_word = answer == "r" || answer == "reject" || answer.rfind("r ", 0) == 0 ||
                             answer.rfind("reject ", 0) == 0;
    if (!reject_word) {
      *output_ << "not understood: \"" << answer << "\"\n";
      continue;
    }
    std::string reason = Trim(answer.substr(answer.find_first_of(' ') == std::string::npos ? answer.size()
                                                                                          : answer.find(' ')));
    while (reason.empty()) {
      *output_ << "reason for rejecting: " << std::flush;
      const std::optional<std::string> more = input_->ReadLine(stop);
      if (!more) return {false, "rejected by the operator"};
      reason = Trim(*more);
    }
    return {false, reason};
  }
}

std::optional<double> OperatorConsole::AskDistance(const std::atomic<bool>& stop) {
  constexpr double kMaxDistanceM = 1000.0;
  for (;;) {
    *output_ << "distance between the start and end marks, m: " << std::flush;
    const std::optional<std::string> line = input_->ReadLine(stop);
    if (!line) return std::nullopt;
    const std::string answer = Trim(*line);
    char* end = nullptr;
    const double metres = std::strtod(answer.c_str(), &end);
    if (!answer.empty() && end == answer.c_str() + answer.size() && std::isfinite(metres) && metres >= 0.0 &&
        metres <= kMaxDistanceM)
      return metres;
    *output_ << "not a distance in metres in [0, 1000]: \"" << answer << "\"\n";
  }
}

TrialOutcome OperatorBody::RunTrial(const TrialRequest& request, const std::atomic<bool>& stop) {
  TrialOutcome outcome;
  outcome.kind = OutcomeKind::kAborted;
  switch (console_->BeforeTrial(request, stop)) {
    case PreTrialChoice::kSkip:
      outcome.reason = "skipped by the operator";
      return outcome;
    case PreTrialChoice::kQuit:
      if (quit_ != nullptr) quit_->store(true);
      outcome.reason = stop.load() ? "interrupted before the trial" : "the operator quit before the trial";
      return outcome;
    case PreTrialChoice::kRun:
      break;
  }
  outcome = inner_->RunTrial(request, stop);
  if (outcome.kind != OutcomeKind::kCompleted) {
    console_->ShowOutcome(outcome);  // shows why; nothing to accept
    return outcome;
  }
  const OperatorVerdict verdict = console_->AfterTrial(outcome, stop);
  if (!verdict.accepted) {
    outcome.kind = OutcomeKind::kFailed;
    outcome.reason = "rejected by the operator: " + verdict.reason;
    return outcome;
  }
  if (ask_distance_) {
    const std::optional<double> distance = console_->AskDistance(stop);
    if (!distance) {
      outcome.kind = OutcomeKind::kAborted;
      outcome.reason = "no distance between the marks was entered";
      return outcome;
    }
    outcome.speed_source = "operator";
    outcome.operator_distance_m = *distance;
  }
  return outcome;
}

}  // namespace gaitopt::robot
