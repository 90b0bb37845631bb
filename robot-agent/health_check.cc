#include "robot-agent/health_check.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

namespace gaitopt::robot {
namespace {

std::string Format(const char* format, double a, double b = 0.0, double c = 0.0) {
  char text[160];
  std::snprintf(text, sizeof text, format, a, b, c);
  return text;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

std::string Joined(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "\"" : ", \"") + name + "\"";
  return text.empty() ? "none" : text;
}

CheckResult LinkCheck(const char* name, const LinkStatus& link, long messages, const char* peer, const char* hint) {
  if (link.matched == 0)
    return {name, false, link.topic + ": no " + peer + " matched (" + hint + ")"};
  if (messages == 0)
    return {name, false, link.topic + ": matched " + std::to_string(link.matched) + " " + peer +
                             "(s), but nothing arrived"};
  return {name, true, link.topic + ": " + std::to_string(link.matched) + " " + peer + "(s), " +
                          std::to_string(messages) + " message(s)"};
}

CheckResult RateCheck(const char* name, const std::string& what, long samples, double window_s, double expected_hz,
                      double fraction) {
  const double rate = window_s > 0.0 ? static_cast<double>(samples) / window_s : 0.0;
  const bool ok = window_s > 0.0 && rate >= fraction * expected_hz;
  return {name, ok, what + Format(" at %.1f Hz (expected %g Hz, at least %g Hz)", rate, expected_hz,
                                  fraction * expected_hz)};
}

CheckResult StampCheck(const char* name, const std::vector<double>& ages_s, long unstamped, double max_age_s) {
  if (ages_s.empty())
    return {name, unstamped > 0,
            unstamped > 0 ? "unstamped (header stamp 0): the receipt time is used" : "no stamped sample arrived"};
  const double age = Median(ages_s);
  if (age > max_age_s)
    return {name, false, Format("stale: stamps %.3f s behind the receipt time (median; at most %g s): old data, "
                                "or the publisher's clock is behind this computer's", age, max_age_s)};
  if (age < -max_age_s)
    return {name, false, Format("stamps %.3f s ahead of the receipt time (median; at most %g s): the publisher's "
                                "clock is ahead of this computer's", -age, max_age_s)};
  return {name, true, Format("fresh: stamps %.4f s behind the receipt time (median)", age)};
}

double WallNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// A size with Cyclone's memsize units; nullopt for "default" or a malformed one (error set).
std::optional<long long> ParseMemsize(const std::string& text, std::string* error) {
  if (text == "default") return std::nullopt;
  std::size_t end = 0;
  double number = 0.0;
  try {
    number = std::stod(text, &end);
  } catch (const std::exception&) {
    *error = "SocketReceiveBufferSize \"" + text + "\" is not a size";
    return std::nullopt;
  }
  std::string unit = text.substr(end);
  unit.erase(0, unit.find_first_not_of(' '));
  double scale = 0.0;
  if (unit.empty() || unit == "B") scale = 1.0;
  else if (unit == "KiB" || unit == "kB" || unit == "KB") scale = 1024.0;
  else if (unit == "MiB" || unit == "MB") scale = 1024.0 * 1024.0;
  else if (unit == "GiB" || unit == "GB") scale = 1024.0 * 1024.0 * 1024.0;
  if (scale == 0.0 || !std::isfinite(number) || number < 0.0) {
    *error = "SocketReceiveBufferSize \"" + text + "\" is not a size";
    return std::nullopt;
  }
  return static_cast<long long>(number * scale);
}

// The value of attribute `name` in the tag text, or nullopt.
std::optional<std::string> Attribute(const std::string& tag, const std::string& name) {
  for (std::size_t at = tag.find(name); at != std::string::npos; at = tag.find(name, at + 1)) {
    const bool starts = at > 0 && std::isspace(static_cast<unsigned char>(tag[at - 1]));
    std::size_t k = at + name.size();
    while (k < tag.size() && tag[k] == ' ') ++k;
    if (!starts || k >= tag.size() || tag[k] != '=') continue;
    ++k;
    while (k < tag.size() && tag[k] == ' ') ++k;
    if (k >= tag.size() || (tag[k] != '"' && tag[k] != '\'')) continue;
    const std::size_t close = tag.find(tag[k], k + 1);
    if (close == std::string::npos) return std::nullopt;
    return tag.substr(k + 1, close - k - 1);
  }
  return std::nullopt;
}

// The request in one XML document (nullopt: none); the last element wins, as in Cyclone.
Result<std::optional<long long>> RequestInXml(const std::string& xml) {
  std::optional<long long> requested;
  const std::string element = "<SocketReceiveBufferSize";
  for (std::size_t at = xml.find(element); at != std::string::npos; at = xml.find(element, at + 1)) {
    const std::size_t close = xml.find('>', at);
    if (close == std::string::npos) return Status::InvalidArgument("SocketReceiveBufferSize: unterminated element");
    const std::string tag = xml.substr(at, close - at);
    std::string error;
    std::optional<long long> bytes;
    if (std::optional<std::string> min = Attribute(tag, "min")) bytes = ParseMemsize(*min, &error);
    if (!bytes && error.empty())
      if (std::optional<std::string> max = Attribute(tag, "max")) bytes = ParseMemsize(*max, &error);
    if (!error.empty()) return Status::InvalidArgument(error);
    if (bytes) requested = bytes;
  }
  return requested;
}

}  // namespace

bool HealthReport::ok() const {
  return std::all_of(checks.begin(), checks.end(), [](const CheckResult& c) { return c.ok; });
}

std::string HealthReport::Failures() const {
  std::string names;
  for (const CheckResult& c : checks)
    if (!c.ok) names += (names.empty() ? "" : ", ") + c.name;
  return names;
}

std::string HealthReport::Format() const {
  std::string text;
  for (const CheckResult& c : checks) text += "check " + c.name + (c.ok ? " ok: " : " FAILED: ") + c.detail + "\n";
  return text;
}

HealthReport EvaluateDrivers(const DriverObservation& seen, const RobotConfig& config) {
  const CheckConfig& check = config.check;
  HealthReport report;
  std::vector<CheckResult>& out = report.checks;
  out.push_back(seen.commands.matched == 0
                    ? CheckResult{"motors.commands", false,
                                  seen.commands.topic + ": no subscriber (is the controller \"" +
                                      config.motors.controller + "\" loaded and active?)"}
                    : CheckResult{"motors.commands", true,
                                  seen.commands.topic + ": " + std::to_string(seen.commands.matched) + " subscriber(s)"});
  out.push_back(LinkCheck("motors.joint_states", seen.joint_states, seen.joints_seen.messages, "publisher",
                          "is joint_state_broadcaster running, on this ROS domain?"));
  std::vector<std::string> missing;
  for (const JointConfig& joint : config.motors.joints)
    if (std::find(seen.joints_seen.last_names.begin(), seen.joints_seen.last_names.end(), joint.name) ==
        seen.joints_seen.last_names.end())
      missing.push_back(joint.name);
  if (seen.joints_seen.messages == 0) out.push_back({"motors.joint_names", false, "no joint state arrived"});
  else if (!missing.empty())
    out.push_back({"motors.joint_names", false, "the joint states lack " + Joined(missing) + "; they name " +
                                                    Joined(seen.joints_seen.last_names)});
  else out.push_back({"motors.joint_names", true, "all 4 configured joints are in the joint states"});
  out.push_back(RateCheck("motors.joint_state_rate", "complete joint states", seen.joint_samples, seen.window_s,
                          config.motors.joint_state_rate_hz, check.min_rate_fraction));
  out.push_back(StampCheck("motors.joint_state_stamps", seen.joint_ages_s,
                           seen.joint_samples - static_cast<long>(seen.joint_ages_s.size()), check.max_stamp_age_s));
  if (seen.battery_configured) {
    out.push_back(LinkCheck("battery.topic", seen.battery, seen.battery_messages, "publisher",
                            "is the battery driver running, on this topic?"));
    out.push_back(RateCheck("battery.rate", "readings with a voltage and a current", seen.battery_readings,
                            seen.window_s, config.energy.rate_hz, check.min_rate_fraction));
  }
  if (seen.imu_configured) {
    out.push_back(LinkCheck("imu.topic", seen.imu, seen.imu_messages, "publisher", "is the IMU driver running, on this topic?"));
    if (seen.imu_messages > 0 && seen.imu_readings == 0)
      out.push_back({"imu.orientation", false,
                     "messages arrive, but none carries an orientation and a finite acceleration (orientation_covariance[0] "
                     "= -1 is a raw driver): publish an attitude filter's output, e.g. imu_filter_madgwick's imu/data"});
    else if (seen.imu_readings > 0)
      out.push_back({"imu.orientation", true, std::to_string(seen.imu_readings) + " reading(s) with an orientation"});
    out.push_back(RateCheck("imu.rate", "readings with an orientation", seen.imu_readings, seen.window_s,
                            config.imu.rate_hz, check.min_rate_fraction));
    out.push_back(StampCheck("imu.stamps", seen.imu_ages_s, 0, check.max_stamp_age_s));
    if (config.imu.HasLeverArm() && seen.imu_readings > 0) {
      if (seen.imu_gyro_readings < seen.imu_readings)
        out.push_back({"imu.angular_velocity", false,
                       std::to_string(seen.imu_readings - seen.imu_gyro_readings) + " of " + std::to_string(seen.imu_readings) +
                           " reading(s) without an angular velocity (angular_velocity_covariance[0] = -1, or not finite): imu.lever_arm_m "
                           "needs the gyroscope; publish it, or measure heights at the IMU with lever_arm_m [0, 0, 0]"});
      else
        out.push_back({"imu.angular_velocity", true, "every reading has one, for imu.lever_arm_m"});
    }
  }
  if (config.mocap.backend == MocapBackend::kNone) {
    out.push_back({"mocap.topic", true, "none configured: heights from the IMU, the speed from the operator, pitch and "
                                        "roll limits from the IMU's attitude; safety.corridor is not enforced"});
    return report;
  }
  if (seen.mocap_replay) {
    out.push_back({"mocap.topic", true, "csv replay: no live motion capture to check"});
    return report;
  }
  out.push_back(LinkCheck("mocap.topic", seen.mocap, seen.mocap_messages, "publisher",
                          "is the motion-capture bridge running, on this topic?"));
  if (seen.mocap_messages > 0 && seen.mocap_frames == 0)
    out.push_back({"mocap.body", false, "messages arrive, but none carries the configured " +
                                            std::string(MocapBackendName(config.mocap.backend)) + " body (" +
                                            (config.mocap.rigid_body.empty()
                                                 ? config.mocap.frame_id + " -> " + config.mocap.child_frame_id
                                                 : "rigid body \"" + config.mocap.rigid_body + "\"") +
                                            ")"});
  else if (seen.mocap_frames > 0 && seen.mocap_tracked == 0)
    out.push_back({"mocap.body", false, "the body is in the frames but not tracked (occluded, or markers lost)"});
  else if (seen.mocap_frames == 0) out.push_back({"mocap.body", false, "no frame arrived"});
  else
    out.push_back({"mocap.body", true, std::to_string(seen.mocap_tracked) + " of " + std::to_string(seen.mocap_frames) +
                                           " frame(s) tracked"});
  out.push_back(RateCheck("mocap.rate", "tracked frames", seen.mocap_tracked, seen.window_s, config.mocap.rate_hz,
                          check.min_rate_fraction));
  out.push_back(StampCheck("mocap.stamps", seen.mocap_ages_s, 0, check.max_stamp_age_s));
  return report;
}

HealthReport CheckDrivers(MotorBus* motors, MocapSource* mocap, PowerSource* battery, ImuSource* imu,
                          const RobotConfig& config, const std::atomic<bool>& stop) {
  DriverObservation seen;
  seen.mocap_replay = config.mocap.backend == MocapBackend::kCsv || mocap == nullptr;
  seen.battery_configured = battery != nullptr;
  seen.imu_configured = imu != nullptr;
  const auto poll = [&](bool measuring) {
    const double now = WallNow();
    if (Result<std::vector<JointSample>> samples = motors->Poll(); samples.ok() && measuring) {
      for (const JointSample& s : *samples) {
        ++seen.joint_samples;
        if (s.stamp_unix_s != 0.0) seen.joint_ages_s.push_back(now - s.stamp_unix_s);
      }
    }
    if (battery != nullptr)
      if (Result<std::vector<PowerSample>> readings = battery->Poll(); readings.ok() && measuring)
        seen.battery_readings += static_cast<long>(readings->size());
    if (imu != nullptr)
      if (Result<std::vector<ImuReading>> readings = imu->Poll(); readings.ok() && measuring) {
        seen.imu_readings += static_cast<long>(readings->size());
        seen.imu_gyro_readings += std::count_if(readings->begin(), readings->end(),
                                                [](const ImuReading& r) { return r.has_angular_velocity; });
        for (const ImuReading& r : *readings) seen.imu_ages_s.push_back(now - r.stamp_unix_s);
      }
    if (seen.mocap_replay) return;
    if (Result<std::vector<MocapSample>> frames = mocap->Poll(now); frames.ok() && measuring) {
      for (const MocapSample& f : *frames) {
        ++seen.mocap_frames;
        if (!f.valid) continue;
        ++seen.mocap_tracked;
        seen.mocap_ages_s.push_back(now - f.stamp_unix_s);
      }
    }
  };
  const auto started = [&] {
    return motors->CommandLink().matched != 0 && motors->FeedbackSeen().messages > 0 &&
           (seen.mocap_replay || mocap->MessagesTaken() > 0) && (battery == nullptr || battery->MessagesTaken() > 0) && (imu == nullptr || imu->MessagesTaken() > 0);
  };
  using Clock = std::chrono::steady_clock;
  const auto tick = std::chrono::milliseconds(2);
  const Clock::time_point give_up = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                       std::chrono::duration<double>(config.check.discovery_s));
  while (!stop.load() && !started() && Clock::now() < give_up) {
    poll(false);
    std::this_thread::sleep_for(tick);
  }
  poll(false);  // what queued during discovery is not part of the window
  const Clock::time_point begin = Clock::now();
  const Clock::time_point end =
      begin + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(config.check.window_s));
  while (!stop.load() && Clock::now() < end) {
    std::this_thread::sleep_for(tick);
    poll(true);
  }
  seen.window_s = std::chrono::duration<double>(Clock::now() - begin).count();
  seen.commands = motors->CommandLink();
  seen.joint_states = motors->FeedbackLink();
  seen.joints_seen = motors->FeedbackSeen();
  if (battery != nullptr) {
    seen.battery = battery->Link();
    seen.battery_messages = battery->MessagesTaken();
  }
  if (imu != nullptr) {
    seen.imu = imu->Link();
    seen.imu_messages = imu->MessagesTaken();
  }
  if (!seen.mocap_replay) {
    seen.mocap = mocap->Link();
    seen.mocap_messages = mocap->MessagesTaken();
  }
  return EvaluateDrivers(seen, config);
}

Result<std::optional<long long>> RequestedReceiveBufferBytes(const std::string& dds_config) {
  std::optional<long long> requested;
  if (dds_config.empty()) return requested;
  std::size_t begin = 0;
  while (begin <= dds_config.size()) {
    // Inline XML may hold commas; only a list of URIs/paths is split.
    std::size_t end = dds_config.front() == '<' ? dds_config.size() : dds_config.find(',', begin);
    if (end == std::string::npos) end = dds_config.size();
    std::string item = dds_config.substr(begin, end - begin);
    item.erase(0, item.find_first_not_of(" \t\n"));
    begin = end + 1;
    if (item.empty()) continue;
    std::string xml;
    if (item.front() == '<') {
      xml = item;
    } else {
      const std::string path = item.rfind("file://", 0) == 0 ? item.substr(7) : item;
      std::ifstream in(path);
      if (!in) return Status::IOError("cannot read the DDS config " + path);
      std::ostringstream text;
      text << in.rdbuf();
      xml = text.str();
    }
    Result<std::optional<long long>> in_item = RequestInXml(xml);
    if (!in_item.ok()) return Status::InvalidArgument("DDS config " + item.substr(0, 200) + ": " + in_item.message());
    if (*in_item) requested = *in_item;
  }
  return requested;
}

Result<long long> ReadRmemMax(const std::string& path) {
  std::ifstream in(path);
  long long bytes = 0;
  if (!(in >> bytes) || bytes <= 0) return Status::IOError("cannot read net.core.rmem_max from " + path);
  return bytes;
}

CheckResult CheckSocketBuffer(std::optional<long long> requested, long long rmem_max) {
  const std::string limit = "net.core.rmem_max = " + std::to_string(rmem_max) + " B";
  if (!requested) return {"dds.socket_buffer", true, "the DDS config asks for no receive buffer size; " + limit};
  if (*requested > rmem_max)
    return {"dds.socket_buffer", false,
            "the DDS config asks for a " + std::to_string(*requested) + " B receive buffer, above " + limit +
                ": raise it (deploy/sysctl.d/60-gaitopt.conf, then sysctl --system)"};
  return {"dds.socket_buffer", true, std::to_string(*requested) + " B asked, within " + limit};
}

}  // namespace gaitopt::robot
