#include "server/cli_format.h"

#include "query/regret.h"

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <sstream>
#include <vector>

namespace gaitopt::server {
namespace {

using nlohmann::json;

std::string Number(const json& value, const char* format = "%.4g") {
  if (!value.is_number()) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value.get<double>());
  return buffer;
}

std::string Text(const json& value) {
  if (value.is_string()) return value.get<std::string>();
  if (value.is_null()) return "-";
  return value.dump();
}

std::string Time(const json& unix_ms) {
  if (!unix_ms.is_number()) return "-";
  const std::time_t seconds = static_cast<std::time_t>(unix_ms.get<std::int64_t>() / 1000);
  std::tm local{};
  gmtime_r(&seconds, &local);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%d %H:%M:%SZ", &local);
  return buffer;
}

// Left-aligned columns sized to their widest cell.
std::string Table(const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::size_t> widths;
  for (const auto& row : rows)
    for (std::size_t c = 0; c < row.size(); ++c) {
      if (widths.size() <= c) widths.push_back(0);
      widths[c] = std::max(widths[c], row[c].size());
    }
  std::ostringstream out;
  for (const auto& row : rows) {
    for (std::size_t c = 0; c < row.size(); ++c) {
      out << row[c];
      if (c + 1 < row.size()) out << std::string(widths[c] - row[c].size() + 2, ' ');
    }
    out << "\n";
  }
  return out.str();
}

std::string Csv(const std::vector<std::vector<std::string>>& rows) {
  std::ostringstream out;
  for (const auto& row : rows) {
    for (std::size_t c = 0; c < row.size(); ++c) {
      std::string cell = row[c] == "-" ? "" : row[c];
      if (cell.find_first_of(",\"\n") != std::string::npos) {
        std::string quoted = "\"";
        for (char ch : cell) quoted += ch == '"' ? std::string("\"\"") : std::string(1, ch);
        cell = quoted + "\"";
      }
      out << (c ? "," : "") << cell;
    }
    out << "\n";
  }
  return out.str();
}

// "duty=0.5 sweep_rad=1.2 offset_rad=0.1": a gait's parameters in the study's space order (`names`),
// any others after them.
std::string Parameters(const json& parameters, const json& names) {
  std::string text;
  std::vector<std::string> done;
  const auto add = [&](const std::string& name) {
    if (!parameters.contains(name) || std::find(done.begin(), done.end(), name) != done.end()) return;
    text += (text.empty() ? "" : " ") + name + "=" + Number(parameters.at(name), "%.5g");
    done.push_back(name);
  };
  if (names.is_array())
    for (const json& name : names)
      if (name.is_string()) add(name.get<std::string>());
  for (auto it = parameters.begin(); it != parameters.end(); ++it) add(it.key());
  return text;
}

// The space order of a study show answer's config.
json SpaceNames(const json& study) {
  json names = json::array();
  if (study.contains("config") && study.at("config").contains("space"))
    for (const json& range : study.at("config").at("space")) names.push_back(range.value("name", ""));
  return names;
}

std::string BestLine(const json& best, const json& names) {
  if (best.is_null()) return "none yet\n";
  std::ostringstream out;
  out << "trial " << best.at("id") << " (#" << best.at("seq") << "): cost " << Number(best.at("cost"), "%.5g")
      << ", speed " << Number(best.at("speed_mps"), "%.3f") << " m/s, harmonic score "
      << Number(best.at("harmonic_score"), "%.4g") << ", specific resistance "
      << Number(best.at("specific_resistance"), "%.3g") << "\n  gait: " << Parameters(best.at("parameters"), names) << "\n";
  return out.str();
}

std::string ArmParameters(const json& arm, const json& names) { return Parameters(arm.at("parameters"), names); }

std::string Hyperparameters(const json& hyper) {
  std::ostringstream out;
  out << "hyper-parameters (" << Text(hyper.value("source", json())) << "; inputs scaled to [0,1], reward standardised"
      << " by mean " << Number(hyper.value("reward_mean", json()), "%.5g") << ", sd "
      << Number(hyper.value("reward_sd", json()), "%.4g") << "):\n  length scales:";
  for (auto it = hyper.at("length_scales").begin(); it != hyper.at("length_scales").end(); ++it)
    out << " " << it.key() << "=" << Number(it.value(), "%.4g");
  out << "\n  signal variance " << Number(hyper.value("signal_variance", json()), "%.4g") << ", noise variance "
      << Number(hyper.value("noise_variance", json()), "%.4g") << " (standardised units)\n";
  return out.str();
}

std::string Posterior(const json& answer) {
  const json names = answer.value("parameters", json::array());
  std::ostringstream out;
  out << "posterior of study " << Text(answer.at("study")) << " after " << answer.at("trial_count")
      << " observations (" << answer.at("arms_total") << " arms; next ask t = " << answer.at("next_t")
      << ", quantile " << Number(answer.at("quantile"), "%.4g") << ", " << answer.at("pending").size()
      << " pending)\n";
  out << Hyperparameters(answer.at("hyperparameters"));
  out << "arms by UCL index Q = mean + sd * quantile of the reward R = -C, shown as the cost -Q so that every "
         "column reads lower is better:\n";
  std::vector<std::vector<std::string>> rows = {
      {"RANK", "ARM", "GAIT", "MEAN COST (lower better)", "SD", "UCL AS COST -Q (lower better)", "RUNS"}};
  int rank = 0;
  for (const json& arm : answer.at("arms"))
    rows.push_back({std::to_string(++rank), arm.at("arm").dump(), ArmParameters(arm, names),
                    Number(arm.at("mean_cost"), "%.5g"), Number(arm.at("sd_reward"), "%.4g"),
                    arm.at("ucl_reward").is_number() ? Number(json(-arm.at("ucl_reward").get<double>()), "%.5g") : "-",
                    arm.at("observations").dump()});
  out << Table(rows);
  const json& best = answer.at("best_mean");
  out << "best posterior mean: arm " << best.at("arm") << " (" << ArmParameters(best, names) << "), mean cost "
      << Number(best.at("mean_cost"), "%.5g") << " +- " << Number(best.at("sd_reward"), "%.4g") << "\n";
  return out.str();
}

std::string Best(const json& answer) {
  const json names = answer.value("parameters", json::array());
  if (answer.value("basis", "") != "posterior_mean")
    return "best gait of study " + Text(answer.at("study")) + ": " + BestLine(answer.at("best"), names);
  std::ostringstream out;
  const json& arm = answer.at("posterior_best");
  out << "best gait of study " << Text(answer.at("study")) << " by posterior mean (ucl): ";
  if (arm.is_null()) {
    out << "no posterior yet\n";
  } else {
    const json& observed = arm.at("observed");
    out << "arm " << arm.at("arm") << ", posterior mean cost " << Number(arm.at("mean_cost"), "%.5g") << " +- "
        << Number(arm.at("sd_reward"), "%.4g") << "; " << observed.at("trials") << " trial(s) run there, mean cost "
        << Number(observed.at("mean_cost"), "%.5g") << ", specific resistance "
        << Number(observed.at("mean_specific_resistance"), "%.3g") << "\n  gait: " << ArmParameters(arm, names) << "\n";
  }
  out << "lowest-cost trial: " << BestLine(answer.at("best"), names);
  return out.str();
}

// "running", "completed", or "stopped" for a running study that hands out no trials; "(archived)" after.
std::string StateText(const json& study) {
  std::string state = Text(study.at("state"));
  if (state == "running" && study.value("stopped", false)) state = "stopped";
  if (study.value("archived", false)) state += " (archived)";
  return state;
}

std::string StudyList(const json& answer) {
  std::vector<std::vector<std::string>> rows = {{"NAME", "ALGORITHM", "STATE", "PROGRESS", "RUNNING", "BEST COST"}};
  for (const json& study : answer.at("studies"))
    rows.push_back({Text(study.at("name")), Text(study.at("algorithm")), StateText(study),
                    std::to_string(study.at("completed").get<int>()) + "/" + std::to_string(study.at("budget").get<int>()),
                    std::to_string(study.at("issued").get<int>()), Number(study.at("best_cost"), "%.5g")});
  return rows.size() == 1 ? "no studies\n" : Table(rows);
}

std::string StudyShow(const json& answer) {
  const json& study = answer.at("study");
  const json& progress = study.at("progress");
  std::ostringstream out;
  out << "study " << Text(study.at("name")) << " (" << Text(study.at("algorithm")) << ", seed " << study.at("seed")
      << ")\n";
  out << "state: " << StateText(study) << "\n";
  out << "progress: " << progress.at("completed") << "/" << progress.at("budget") << " completed, "
      << progress.at("issued") << " running, " << progress.at("failed") << " failed, " << progress.at("abandoned")
      << " abandoned\n";
  out << "created: " << Time(study.at("created_unix_ms")) << "\n";
  out << "best so far: " << BestLine(study.at("best"), SpaceNames(study));
  if (study.contains("queued") && !study.at("queued").empty()) {
    out << "queued gaits (run next, oldest first):\n";
    for (const json& gait : study.at("queued"))
      out << "  " << gait.at("id") << ": " << Parameters(gait.at("parameters"), SpaceNames(study)) << " (by "
          << Text(gait.at("requested_by")) << ", " << Time(gait.at("enqueued_unix_ms")) << ")\n";
  }
  if (study.contains("calibration") && !study.at("calibration").is_null()) {
    const json& calibration = study.at("calibration");
    out << "simulator calibration (eq. 1, from " << calibration.at("samples") << " trials, rms "
        << Number(calibration.at("rms"), "%.4g") << ", " << Time(calibration.at("created_unix_ms")) << "):";
    for (auto it = calibration.at("gamma").begin(); it != calibration.at("gamma").end(); ++it)
      out << " " << it.key() << "=" << Number(it.value(), "%.5g");
    out << "\n";
  }
  return out.str();
}

// CSV carries every field at full precision; the text table the ones a person scans.
std::string Trials(const json& answer, bool csv) {
  const json& names = answer.at("parameters");
  const std::vector<const char*> metrics =
      csv ? std::vector<const char*>{"cost", "speed_mps", "harmonic_score", "reward", "specific_resistance",
                                     "energy_j", "distance_m"}
          : std::vector<const char*>{"cost", "speed_mps", "harmonic_score", "specific_resistance"};
  std::vector<std::string> header = {"seq", "id", "state", "agent_id"};
  if (!csv) header.push_back("source");
  for (const json& name : names) header.push_back(name.get<std::string>());
  header.insert(header.end(), metrics.begin(), metrics.end());
  if (csv) {
    // Columns added later go at the end, so scripts that read the older ones by position keep working.
    header.insert(header.end(), {"issued_unix_ms", "finished_unix_ms", "reason", "deadline_unix_ms", "retry_of",
                                 "timing_jitter_s", "source", "energy_source", "late_feedback_fraction",
                                 "height_source", "speed_source", "operator_distance_m"});
  } else {
    header.insert(header.end(), {"finished", "reason"});
  }
  std::vector<std::vector<std::string>> rows = {header};
  const char* format = csv ? "%.17g" : "%.4g";
  for (const json& trial : answer.at("trials")) {
    const std::string source = Text(trial.value("source", json("optimizer")));
    std::vector<std::string> row = {std::to_string(trial.at("seq").get<int>()), trial.at("id").dump(),
                                    Text(trial.at("state")), Text(trial.at("agent_id"))};
    if (!csv) row.push_back(source);
    for (const json& name : names) row.push_back(Number(trial.at("parameters").at(name.get<std::string>()), format));
    for (const char* column : metrics) row.push_back(Number(trial.at(column), format));
    if (csv) {
      row.push_back(trial.at("issued_unix_ms").dump());
      row.push_back(trial.at("finished_unix_ms").is_null() ? "" : trial.at("finished_unix_ms").dump());
    } else {
      row.push_back(Time(trial.at("finished_unix_ms")));
    }
    row.push_back(trial.at("reason").get<std::string>());
    if (csv) {
      row.push_back(trial.at("deadline_unix_ms").dump());
      row.push_back(trial.at("retry_of").is_null() ? "" : trial.at("retry_of").dump());
      row.push_back(Number(trial.at("timing_jitter_s"), format));
      row.push_back(source);
      row.push_back(trial.value("energy_source", json(nullptr)).is_null() ? "" : Text(trial.at("energy_source")));
      row.push_back(Number(trial.value("late_feedback_fraction", json(nullptr)), format));
      const json height_source = trial.value("height_source", json(nullptr));
      row.push_back(height_source.is_string() ? height_source.get<std::string>() : "");
      const json speed_source = trial.value("speed_source", json(nullptr));
      row.push_back(speed_source.is_string() ? speed_source.get<std::string>() : "");
      row.push_back(Number(trial.value("operator_distance_m", json(nullptr)), format));
    }
    rows.push_back(row);
  }
  return csv ? Csv(rows) : Table(rows);
}

std::string Agents(const json& answer) {
  std::vector<std::vector<std::string>> rows = {
      {"ID", "KIND", "HOST", "PID", "STATE", "STUDY", "TRIAL", "CONNECTED", "LAST SEEN", "IDENTITY", "EXPIRES"}};
  for (const json& agent : answer.at("agents")) {
    // An identity is shown only as the server authenticated it; a plain (unsecured) domain has none.
    const bool authenticated = agent.value("authenticated", false);
    const std::string identity = Text(agent.value("identity", json("")));
    rows.push_back({Text(agent.at("id")), Text(agent.at("kind")), Text(agent.at("host")), agent.at("pid").dump(),
                    Text(agent.at("state")), Text(agent.at("study")), agent.at("current_trial").dump(),
                    agent.at("connected").get<bool>() ? "yes" : "no", Time(agent.at("last_seen_unix_ms")),
                    authenticated ? (identity.empty() ? "authenticated" : identity) : "unauthenticated",
                    authenticated && agent.value("identity_expires_unix_ms", 0) > 0
                        ? Time(agent.at("identity_expires_unix_ms"))
                        : "-"});
  }
  return rows.size() == 1 ? "no agents seen\n" : Table(rows);
}

std::string Events(const json& answer) {
  std::vector<std::vector<std::string>> rows = {{"TIME", "KIND", "TRIAL", "AGENT", "DETAIL"}};
  for (const json& event : answer.at("events"))
    rows.push_back({Time(event.at("unix_ms")), Text(event.at("kind")),
                    event.at("trial_id").is_null() ? "-" : event.at("trial_id").dump(), Text(event.at("agent_id")),
                    Text(event.at("detail"))});
  return Table(rows);
}

}  // namespace

std::string FormatAnswer(const std::string& verb, const json& answer, bool csv) {
  if (verb == "study.list") return StudyList(answer);
  if (verb == "study.delete") return "study '" + Text(answer.at("deleted")) + "' deleted\n";
  if (verb == "study.enqueue" && answer.contains("queued_id"))
    return "queued gait " + answer.at("queued_id").dump() + "; the study's next trials run the queue first\n" +
           StudyShow(answer);
  if (verb == "study.tell" && answer.contains("trial_id"))
    return "recorded trial " + answer.at("trial_id").dump() + " (measured by hand) and told the optimiser\n" +
           StudyShow(answer);
  if (verb.rfind("study.", 0) == 0 && answer.contains("study")) return StudyShow(answer);
  if (verb == "trials") return Trials(answer, csv);
  if (verb == "best") return Best(answer);
  if (verb == "posterior") return Posterior(answer);
  if (verb == "agents") return Agents(answer);
  if (verb == "events") return Events(answer);
  if (verb == "regret") return query::FormatRegret(answer);
  return answer.dump(2) + "\n";
}

}  // namespace gaitopt::server
