// gaitopt: the command line. Creates studies and reads their history, over DDS from a running
// gaitopt-server, or straight from the database file with --db when no server runs (read-only).
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <memory>
#include <iomanip>
#include <thread>

#include <unistd.h>
#include <iostream>
#include <sstream>

#include "idl/control_client.h"
#include "plot/plots.h"
#include "program/program.h"
#include "gait/json_text.h"
#include "server/cli_format.h"
#include "server/control_verbs.h"
#include "query/study_file.h"
#include "storage/server_store.h"
#include "study/study.h"

namespace {

using nlohmann::json;
using gaitopt::Result;
using gaitopt::Status;

// The command line's way to its answers, made on the first question and kept for the next ones (watch
// asks many): a DDS participant with its control client, or the database file.
struct Connection {
  std::unique_ptr<gaitopt::wire::Participant> participant;
  std::unique_ptr<gaitopt::wire::ControlClient> client;
  std::unique_ptr<gaitopt::query::StudyFile> file;
};

struct CliOptions {
  std::shared_ptr<Connection> connection = std::make_shared<Connection>();
  std::string db_path;
  double timeout_s = 5.0;
  bool json_output = false;
  bool csv_output = false;
  bool imu_output = false;  // trace --imu: the IMU's samples instead of the track
  int posterior_top = 10;
  bool posterior_all = false;
};

Result<json> Ask(const gaitopt::program::ProgramOptions& program, const CliOptions& cli, const std::string& verb,
                 const json& body) {
  // One connection per run of the command line, made on its first question (watch asks many).
  Connection& connection = *cli.connection;
  if (cli.db_path.empty()) {
    if (!connection.client) {
      connection.participant = std::make_unique<gaitopt::wire::Participant>(program.domain_id, program.dds_config);
      connection.client =
          std::make_unique<gaitopt::wire::ControlClient>(*connection.participant, gaitopt::wire::DefaultClientId("cli"));
    }
    return connection.client->Ask(verb, body, std::chrono::milliseconds(static_cast<long>(cli.timeout_s * 1000)));
  }
  if (verb == "study.create" || gaitopt::server::IsManagementVerb(verb))
    return Status::InvalidArgument(verb + " needs a running gaitopt-server (--db is read-only)");
  if (!connection.file) {
    Result<std::unique_ptr<gaitopt::query::StudyFile>> opened = gaitopt::query::StudyFile::Open(cli.db_path);
    if (!opened.ok()) return opened.status();
    connection.file = std::move(opened).value();
  }
  return connection.file->Answer(verb, body);
}

Result<json> ReadStudyFile(const std::string& path) {
  Result<std::string> text = gaitopt::ReadTextFile(path, "study file", gaitopt::kMaxJsonBytes);
  if (!text.ok()) return text.status();
  Result<json> study = gaitopt::ParseJsonText(*text);
  if (!study.ok()) return study.status().Prefixed("study file " + path + ": ");
  return study;
}

// The subcommands of the command line, to see which one was given, and the values of their arguments.
struct Command {
  CLI::App* study = nullptr;
  CLI::App* create = nullptr;
  CLI::App* validate = nullptr;
  CLI::App* stop = nullptr;
  CLI::App* resume = nullptr;
  CLI::App* extend = nullptr;
  CLI::App* clone = nullptr;
  CLI::App* archive = nullptr;
  CLI::App* unarchive = nullptr;
  CLI::App* remove = nullptr;
  CLI::App* enqueue = nullptr;
  CLI::App* tell = nullptr;
  std::string gait;
  double tell_cost = 0.0, tell_speed = 0.0;
  CLI::Option* tell_speed_option = nullptr;
  bool all = false, yes = false, agents_all = false;
  std::string trial_state, trial_agent, trial_since, trial_sort = "seq";
  int trial_limit = 0;
  int budget = 0;
  std::string new_name;
  std::vector<std::string> sets;
  CLI::App* list = nullptr;
  CLI::App* show = nullptr;
  CLI::App* trials = nullptr;
  CLI::App* best = nullptr;
  CLI::App* posterior = nullptr;
  CLI::App* agents = nullptr;
  CLI::App* events = nullptr;
  CLI::App* regret = nullptr;
  CLI::App* trace = nullptr;
  CLI::App* watch = nullptr;
  double watch_interval_s = 1.0;
  bool watch_once = false;
  CLI::App* plot = nullptr;
  CLI::App* plot_trace = nullptr;
  CLI::App* plot_fft = nullptr;
  CLI::App* plot_history = nullptr;
  CLI::App* plot_regret = nullptr;
  CLI::App* plot_posterior = nullptr;
  CLI::App* plot_parallel = nullptr;
  CLI::Option* plot_reference_option = nullptr;
  std::string heat_x, heat_y;
  CLI::Option* reference_option = nullptr;  // regret's --reference-cost
  std::string study_file, name, output;
  std::int64_t trial_id = 0, compare_id = 0;
  double reference_cost = 0.0;
  int min_trials = 1;
  std::vector<std::string> against;
};

// `study` with its create, list and show.
void AddStudyCommands(CLI::App& app, Command* command) {
  command->study = app.add_subcommand("study", "create, check, list, show and manage studies")->require_subcommand(1);
  command->create = command->study->add_subcommand("create", "create a study from a JSON study file");
  command->create->add_option("FILE", command->study_file, "study file")->required();
  command->validate = command->study->add_subcommand(
      "validate", "check a study file here, without a server, with the server's messages");
  command->validate->add_option("FILE", command->study_file, "study file")->required();
  command->list = command->study->add_subcommand("list", "list studies with their progress");
  command->list->add_flag("--all", command->all, "archived studies too");
  command->show = command->study->add_subcommand("show", "state, progress n/budget and best gait so far");
  command->show->add_option("NAME", command->name, "study name")->required();
  const auto named = [command](const char* verb, const char* what) {
    CLI::App* sub = command->study->add_subcommand(verb, what);
    sub->add_option("NAME", command->name, "study name")->required();
    return sub;
  };
  command->stop = named("stop", "hand out no new trials (running ones finish)");
  command->resume = named("resume", "hand out trials again after stop");
  command->extend = named("extend", "raise the budget (a study completed by its budget runs again)");
  command->extend->add_option("--budget", command->budget, "the new budget")->required()->check(CLI::PositiveNumber);
  command->clone = named("clone", "a new study from this one's config");
  command->clone->add_option("NEW", command->new_name, "the new study's name")->required();
  command->clone->add_option("--set", command->sets, "KEY=VALUE: replace a field, e.g. budget=30 or trial.duration_s=20");
  command->archive = named("archive", "hide from `study list` (its data is kept; --all shows it)");
  command->unarchive = named("unarchive", "show in `study list` again");
  command->remove = named("delete", "remove a study and all its data (not one that is another study's prior)");
  command->remove->add_flag("--yes", command->yes, "confirm: the study's trials and traces are deleted");
  const char* gait_help = "NAME=VALUE,...: every searched parameter, e.g. duty=0.5,sweep_rad=1.2";
  command->enqueue = named("enqueue", "queue a gait (e.g. a hand-tuned baseline): the next trial runs it");
  command->enqueue->add_option("--gait", command->gait, gait_help)->required();
  command->tell = named("tell", "enter a result measured by hand; marked manual and used by the optimiser");
  command->tell->add_option("--gait", command->gait, gait_help)->required();
  command->tell->add_option("--cost", command->tell_cost, "the measured cost (lower is better)")->required();
  command->tell_speed_option = command->tell->add_option("--speed", command->tell_speed, "the measured speed, m/s");
}

// "duty=0.5,sweep_rad=1.2" as {"duty": 0.5, "sweep_rad": 1.2}; the server checks names and ranges.
Result<json> ParseGait(const std::string& text) {
  json gait = json::object();
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string part = text.substr(start, comma - start);
    const std::size_t equals = part.find('=');
    if (equals == std::string::npos || equals == 0 || equals + 1 == part.size())
      return Status::InvalidArgument("--gait " + text + ": '" + part + "' is not NAME=VALUE (e.g. duty=0.5,sweep_rad=1.2)");
    const std::string name = part.substr(0, equals), value = part.substr(equals + 1);
    char* end = nullptr;
    const double number = std::strtod(value.c_str(), &end);
    if (end != value.c_str() + value.size() || !std::isfinite(number))
      return Status::InvalidArgument("--gait: " + name + " = '" + value + "' is not a finite number");
    if (gait.contains(name)) return Status::InvalidArgument("--gait: " + name + " is given twice");
    gait[name] = number;
    start = comma + 1;
  }
  return gait;
}

// The subcommands that read one study's history, or the server's: trials, best, posterior, agents, events.
void AddHistoryCommands(CLI::App& app, CliOptions* cli, Command* command) {
  command->trials = app.add_subcommand("trials", "every trial of a study");
  command->trials->add_option("NAME", command->name, "study name")->required();
  command->trials->add_flag("--csv", cli->csv_output, "print CSV");
  command->trials->add_option("--state", command->trial_state, "only trials in this state")
      ->check(CLI::IsMember({"issued", "completed", "failed", "abandoned"}));
  command->trials->add_option("--agent", command->trial_agent, "only this agent's trials");
  command->trials->add_option("--since", command->trial_since,
                              "only trials issued since: 2026-12-16T14:00:00Z (UTC), unix ms, or 30m / 2h / 1d ago");
  command->trials->add_option("--sort", command->trial_sort, "seq (issue order, default) or cost (lowest first)")
      ->check(CLI::IsMember({"seq", "cost"}));
  command->trials->add_option("--limit", command->trial_limit, "at most this many (the first after sorting)")
      ->check(CLI::PositiveNumber);
  command->best = app.add_subcommand("best", "the best gait of a study");
  command->best->add_option("NAME", command->name, "study name")->required();
  command->posterior =
      app.add_subcommand("posterior", "a ucl study's posterior: arms by UCL index, hyper-parameters");
  command->posterior->add_option("NAME", command->name, "study name")->required();
  CLI::Option* top =
      command->posterior->add_option("--top", cli->posterior_top, "show the K arms with the largest UCL index (10)")
          ->check(CLI::PositiveNumber);
  command->posterior->add_flag("--all", cli->posterior_all, "show every arm")->excludes(top);
  command->agents = app.add_subcommand("agents", "agents connected to the server");
  command->agents->add_flag("--all", command->agents_all, "agents that are gone too");
  command->events = app.add_subcommand("events", "the audit log, optionally of one study");
  command->events->add_option("NAME", command->name, "study name");
}

// `regret` and its options.
void AddRegretCommand(CLI::App& app, Command* command) {
  CLI::App* regret = app.add_subcommand("regret", "per-trial and cumulative regret of a study");
  command->regret = regret;
  regret->add_option("NAME", command->name, "study name")->required();
  command->reference_option = regret->add_option(
      "--reference-cost", command->reference_cost,
      "regret against this cost, e.g. a simulated robot's noise-free expected best cost (default: the best mean cost known)");
  regret->add_option("--min-trials", command->min_trials, "trials a gait needs to set the best mean cost (default 1)")
      ->check(CLI::Range(1, 1000000));
  regret->add_option("--against", command->against,
                     "studies of the same robot and space whose trials join the best-mean pool");
}

// `watch`: a study's live view.
void AddWatchCommand(CLI::App& app, Command* command) {
  command->watch = app.add_subcommand(
      "watch", "a study's progress, running trials with their deadlines, last costs, best so far and (ucl) the "
               "next proposal, redrawn until it completes");
  command->watch->add_option("NAME", command->name, "study name")->required();
  command->watch->add_option("--interval", command->watch_interval_s, "seconds between redraws (1)")
      ->check(CLI::Range(0.1, 3600.0));
  command->watch->add_flag("--once", command->watch_once, "print one view and exit");
}

// `trace` (one trial's samples) and `plot` with its kinds.
void AddTraceAndPlotCommands(CLI::App& app, CliOptions* cli, Command* command) {
  command->trace = app.add_subcommand("trace", "one trial's stored samples (t_s, z_m, x_m, y_m), as CSV or --json");
  command->trace->add_option("TRIAL_ID", command->trial_id, "trial id (see `gaitopt trials`)")->required()->check(CLI::PositiveNumber);
  command->trace->add_flag("--csv", cli->csv_output, "print CSV (the default)");
  command->trace->add_flag("--imu", cli->imu_output,
                           "an IMU trial's acceleration instead: CSV t_s,accel_z_mps2 at the IMU's rate");
  command->plot = app.add_subcommand("plot", "write a plot as SVG: trace, fft, history, regret, posterior or parallel")
                      ->require_subcommand(1);
  const auto output = [command](CLI::App* sub) {
    sub->add_option("-o,--output", command->output, "the SVG file to write (default: named after what it shows)");
  };
  command->plot_trace = command->plot->add_subcommand("trace", "z(t), x(t) and y(t) of a trial, settle time marked");
  command->plot_trace->add_option("TRIAL_ID", command->trial_id, "trial id")->required()->check(CLI::PositiveNumber);
  output(command->plot_trace);
  command->plot_fft = command->plot->add_subcommand(
      "fft", "a trial's height spectrum with the harmonic windows of the cost shaded and scored");
  command->plot_fft->add_option("TRIAL_ID", command->trial_id, "trial id")->required()->check(CLI::PositiveNumber);
  command->plot_fft->add_option("--compare", command->compare_id, "overlay this trial's spectrum")
      ->check(CLI::PositiveNumber);
  output(command->plot_fft);
  command->plot_history = command->plot->add_subcommand(
      "history", "a study's cost per trial, the best so far, and failed trials");
  command->plot_history->add_option("NAME", command->name, "study name")->required();
  output(command->plot_history);
  command->plot_regret = command->plot->add_subcommand("regret", "a study's per-trial and cumulative regret");
  command->plot_regret->add_option("NAME", command->name, "study name")->required();
  command->plot_reference_option = command->plot_regret->add_option(
      "--reference-cost", command->reference_cost, "regret against this cost (default: the best mean cost known)");
  command->plot_regret->add_option("--min-trials", command->min_trials, "trials a gait needs to set the best mean cost")
      ->check(CLI::Range(1, 1000000));
  output(command->plot_regret);
  command->plot_posterior = command->plot->add_subcommand(
      "posterior", "a ucl study's posterior: slices through the best-mean arm with +-2 sd, and a heat map");
  command->plot_posterior->add_option("NAME", command->name, "study name")->required();
  command->plot_posterior->add_option("--x", command->heat_x, "the heat map's x parameter (default the first)");
  command->plot_posterior->add_option("--y", command->heat_y, "the heat map's y parameter (default the second)");
  output(command->plot_posterior);
  command->plot_parallel = command->plot->add_subcommand("parallel", "a study's trials in parallel coordinates");
  command->plot_parallel->add_option("NAME", command->name, "study name")->required();
  output(command->plot_parallel);
}

// The whole command line: the options every subcommand takes, then the subcommands, which take them too.
void AddCommandLine(CLI::App& app, gaitopt::program::ProgramOptions* program, CliOptions* cli, Command* command) {
  app.require_subcommand(1);
  app.add_option("--db", cli->db_path, "read this database file directly (read-only; no server needed)");
  app.add_option("--timeout", cli->timeout_s, "seconds to wait for the server")->check(CLI::PositiveNumber);
  app.add_flag("--json", cli->json_output, "print the answer as JSON (shapes documented in README.md)");
  gaitopt::program::AddProgramOptions(app, program);
  AddStudyCommands(app, command);
  AddHistoryCommands(app, cli, command);
  AddRegretCommand(app, command);
  AddTraceAndPlotCommands(app, cli, command);
  AddWatchCommand(app, command);
  for (CLI::App* sub : {command->study, command->create, command->list, command->show, command->trials, command->best,
                        command->posterior, command->agents, command->events, command->regret, command->trace,
                        command->plot, command->plot_trace, command->plot_fft, command->plot_history,
                        command->validate, command->stop, command->resume, command->extend, command->clone,
                        command->archive, command->unarchive, command->remove, command->enqueue, command->tell,
                        command->watch,
                        command->plot_regret, command->plot_posterior, command->plot_parallel})
    sub->fallthrough();
}

// A verb of the control protocol and its body.
struct Request {
  std::string verb;
  json body = json::object();
};

std::string TraceCsv(const json& answer, bool imu);

// --since: "2026-12-16T14:00:00Z" (UTC; the Z may be left out), unix milliseconds, or "30m", "2h", "1d"
// (that long ago).
Result<std::int64_t> ParseSince(const std::string& text) {
  const std::int64_t now_ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::size_t used = 0;
  try {
    const long long number = std::stoll(text, &used);
    if (used == text.size()) return static_cast<std::int64_t>(number);
    const std::string unit = text.substr(used);
    const long long unit_ms = unit == "s" ? 1000 : unit == "m" ? 60'000 : unit == "h" ? 3'600'000 : unit == "d" ? 86'400'000 : 0;
    if (unit_ms > 0 && number >= 0) return now_ms - number * unit_ms;
  } catch (const std::exception&) {
  }
  std::tm tm{};
  std::istringstream in(text);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
  if (!in.fail() && (in.peek() == EOF || (in.get() == 'Z' && in.peek() == EOF)))
    return static_cast<std::int64_t>(timegm(&tm)) * 1000;
  return Status::InvalidArgument("--since " + text + ": expected 2026-12-16T14:00:00Z, unix milliseconds, or 30m, 2h, 1d");
}

// The request for the subcommand given on the parsed command line app. Fails when the study file of
// `study create` cannot be read.
Result<Request> RequestOf(const CLI::App& app, const Command& command, const CliOptions& cli) {
  Request request;
  json& body = request.body;
  if (!command.name.empty()) body["name"] = command.name;
  if (*command.regret) {
    if (*command.reference_option) body["reference_cost"] = command.reference_cost;
    body["min_trials"] = command.min_trials;
    if (!command.against.empty()) body["against"] = command.against;
  }
  if (*command.create) {
    Result<json> file = ReadStudyFile(command.study_file);
    if (!file.ok()) return file.status();
    request.verb = "study.create";
    body = {{"study", *file}};
  } else if (*command.trace || *command.plot_trace || *command.plot_fft) {
    request.verb = "trace";
    body = {{"trial_id", command.trial_id}};
  } else if (*command.plot_history || *command.plot_parallel) {
    request.verb = "trials";
  } else if (*command.plot_regret) {
    request.verb = "regret";
    if (*command.plot_reference_option) body["reference_cost"] = command.reference_cost;
    body["min_trials"] = command.min_trials;
  } else if (*command.plot_posterior) {
    request.verb = "posterior";
    body["all"] = true;
  } else if (*command.trials) {
    request.verb = "trials";
    if (!command.trial_state.empty()) body["state"] = command.trial_state;
    if (!command.trial_agent.empty()) body["agent"] = command.trial_agent;
    if (command.trial_sort != "seq") body["sort"] = command.trial_sort;
    if (command.trial_limit > 0) body["limit"] = command.trial_limit;
    if (!command.trial_since.empty()) {
      Result<std::int64_t> since = ParseSince(command.trial_since);
      if (!since.ok()) return since.status();
      body["since_unix_ms"] = *since;
    }
  } else if (*command.agents) {
    request.verb = "agents";
    if (command.agents_all) body["all"] = true;
  } else if (*command.list) {
    request.verb = "study.list";
    if (command.all) body["all"] = true;
  } else if (*command.stop || *command.resume || *command.archive || *command.unarchive) {
    request.verb = "study." + app.get_subcommands().front()->get_subcommands().front()->get_name();
  } else if (*command.extend) {
    request.verb = "study.extend";
    body["budget"] = command.budget;
  } else if (*command.remove) {
    if (!command.yes)
      return Status::InvalidArgument("study delete removes study '" + command.name +
                                     "' with all its trials and traces; add --yes to confirm");
    request.verb = "study.delete";
    body["yes"] = true;
  } else if (*command.enqueue || *command.tell) {
    Result<json> gait = ParseGait(command.gait);
    if (!gait.ok()) return gait.status();
    body["gait"] = *gait;
    request.verb = *command.enqueue ? "study.enqueue" : "study.tell";
    if (*command.tell) {
      body["cost"] = command.tell_cost;
      if (*command.tell_speed_option) body["speed_mps"] = command.tell_speed;
    }
  } else if (*command.clone) {
    request.verb = "study.clone";
    body["new_name"] = command.new_name;
    json set = json::object();
    for (const std::string& assignment : command.sets) {
      const std::size_t equals = assignment.find('=');
      if (equals == std::string::npos || equals == 0)
        return Status::InvalidArgument("--set " + assignment + ": expected KEY=VALUE, e.g. budget=30");
      const std::string value = assignment.substr(equals + 1);
      // A value that reads as JSON (a number, true, a list) is that; anything else is a string.
      json parsed = json::parse(value, nullptr, false);
      set[assignment.substr(0, equals)] = parsed.is_discarded() ? json(value) : parsed;
    }
    body["set"] = set;
  } else if (*command.show) {
    request.verb = "study.show";
  } else if (*command.posterior) {
    request.verb = "posterior";
    if (cli.posterior_all) {
      body["all"] = true;
    } else {
      body["top"] = cli.posterior_top;
    }
  } else {
    request.verb = app.get_subcommands().front()->get_name();
  }
  return request;
}

// Asks for request, from the server or the database file, and prints the answer; returns the exit status.
int AskAndPrint(const gaitopt::program::ProgramOptions& program, const CliOptions& cli, const Request& request) {
  try {
    Result<json> answer = Ask(program, cli, request.verb, request.body);
    if (!answer.ok()) {
      std::cerr << "gaitopt: " << answer.message() << "\n";
      return 1;
    }
    if (cli.json_output) {
      std::cout << answer->dump(2) << "\n";
    } else if (request.verb == "trace") {
      if (cli.imu_output && !answer->contains("imu")) {
        std::cerr << "gaitopt: trial " << answer->at("trial").value("id", json(0)).dump()
                  << " was not scored from an IMU: it has no IMU samples (its heights: trace without --imu)\n";
        return 1;
      }
      std::cout << TraceCsv(*answer, cli.imu_output);
    } else {
      std::cout << gaitopt::server::FormatAnswer(request.verb, *answer, cli.csv_output);
    }
  } catch (const std::exception& error) {
    std::cerr << "gaitopt: " << error.what() << "\n";
    return 1;
  }
  return 0;
}

// `study validate`: the study file checked here as the server checks it at creation (whether a prior
// study exists is the server's to say); returns the exit status.
int ValidateStudyFile(const std::string& path, bool json_output) {
  Result<std::string> text = gaitopt::ReadTextFile(path, "study file", gaitopt::kMaxJsonBytes);
  Result<gaitopt::StudyConfig> config = text.ok() ? gaitopt::ParseStudy(*text) : Result<gaitopt::StudyConfig>(text.status());
  if (!config.ok()) {
    std::cerr << "gaitopt: " << path << ": " << config.message() << "\n";
    return 1;
  }
  if (json_output) {
    std::cout << json{{"file", path}, {"valid", true}, {"study", json::parse(gaitopt::StudyToJson(*config))}}.dump(2)
              << "\n";
    return 0;
  }
  std::cout << path << ": a valid study '" << config->name << "': " << config->algorithm << ", budget "
            << config->budget << ", " << config->GridSize() << " arms over";
  for (const std::string& name : config->ParameterNames()) std::cout << " " << name;
  if (config->prior_study) std::cout << "; prior study '" << *config->prior_study << "' (checked when created)";
  std::cout << "\n";
  return 0;
}

// One frame of `watch`: what the study is doing now. Fails when the study cannot be read.
Result<std::string> WatchFrame(const gaitopt::program::ProgramOptions& program, const CliOptions& cli,
                               const std::string& name, bool* completed) {
  Result<json> show = Ask(program, cli, "study.show", json{{"name", name}});
  if (!show.ok()) return show.status();
  Result<json> trials = Ask(program, cli, "trials", json{{"name", name}});
  if (!trials.ok()) return trials.status();
  const json& study = show->at("study");
  const json& progress = study.at("progress");
  const json names = trials->value("parameters", json::array());
  const auto gait = [&names](const json& parameters) {
    std::string text;
    for (const json& key : names)
      if (key.is_string() && parameters.contains(key.get<std::string>()))
        text += (text.empty() ? "" : " ") + key.get<std::string>() + "=" +
                gaitopt::plot::Number(parameters.at(key.get<std::string>()).get<double>());
    return text;
  };
  const std::int64_t now_ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::ostringstream out;
  std::string state = study.at("state").get<std::string>();
  if (state == "running" && study.value("stopped", false)) state = "stopped";
  *completed = state == "completed";
  out << "study " << name << " (" << study.at("algorithm").get<std::string>() << "): " << state << ", "
      << progress.at("completed") << "/" << progress.at("budget") << " completed, " << progress.at("issued")
      << " running, " << progress.at("failed") << " failed, " << progress.at("abandoned") << " abandoned\n";
  std::vector<const json*> done;
  bool any_running = false;
  for (const json& trial : trials->at("trials")) {
    if (trial.at("state") == "issued") {
      if (!any_running) out << "running:\n";
      any_running = true;
      const double elapsed_s = static_cast<double>(now_ms - trial.at("issued_unix_ms").get<std::int64_t>()) / 1000.0;
      const double left_s = static_cast<double>(trial.value("deadline_unix_ms", now_ms) - now_ms) / 1000.0;
      out << "  trial " << trial.at("id") << " (#" << trial.at("seq") << ") on " << trial.at("agent_id").get<std::string>()
          << ": " << gaitopt::plot::Number(elapsed_s, 3) << " s elapsed, deadline "
          << (left_s >= 0 ? "in " + gaitopt::plot::Number(left_s, 3) + " s" : gaitopt::plot::Number(-left_s, 3) + " s ago")
          << "; " << gait(trial.at("parameters")) << "\n";
    } else if (trial.at("cost").is_number()) {
      done.push_back(&trial);
    }
  }
  if (!any_running) out << "running: none\n";
  out << "last costs (lower is better):";
  for (std::size_t i = done.size() > 8 ? done.size() - 8 : 0; i < done.size(); ++i)
    out << "  #" << done[i]->at("seq") << " " << gaitopt::plot::Number(done[i]->at("cost").get<double>(), 4);
  out << (done.empty() ? " none yet\n" : "\n");
  const json& best = study.at("best");
  if (best.is_null()) {
    out << "best so far: none yet\n";
  } else {
    out << "best so far: trial " << best.at("id") << " (#" << best.at("seq") << "), cost "
        << gaitopt::plot::Number(best.at("cost").get<double>(), 5) << "; " << gait(best.at("parameters")) << "\n";
  }
  if (study.at("algorithm") == "ucl" && !*completed) {
    Result<json> posterior = Ask(program, cli, "posterior", json{{"name", name}, {"top", 1}});
    if (posterior.ok() && !posterior->at("arms").empty()) {
      const json& next = posterior->at("arms").at(0);
      out << "next proposal (largest UCL index): arm " << next.at("arm") << ", " << gait(next.at("parameters"))
          << "; mean cost " << gaitopt::plot::Number(next.at("mean_cost").get<double>(), 5) << ", UCL as cost "
          << gaitopt::plot::Number(-next.at("ucl_reward").get<double>(), 5) << "\n";
    }
  }
  return out.str();
}

// `watch`: redraws the study's view in place (on a terminal) until it completes; returns the exit status.
int Watch(const gaitopt::program::ProgramOptions& program, const CliOptions& cli, const Command& command) {
  const bool terminal = isatty(STDOUT_FILENO) != 0;
  gaitopt::program::InstallStopSignals();  // Ctrl-C ends the watch between views
  try {
    for (;;) {
      bool completed = false;
      Result<std::string> frame = WatchFrame(program, cli, command.name, &completed);
      if (!frame.ok()) {
        std::cerr << "gaitopt: " << frame.message() << "\n";
        return 1;
      }
      // On a terminal the view is redrawn in place; into a file or pipe each view follows the last.
      if (terminal && !command.watch_once) std::cout << "\033[H\033[J";
      std::cout << *frame << std::flush;
      if (completed || command.watch_once || gaitopt::program::StopRequested().load()) return 0;
      if (!terminal) std::cout << "\n";
      const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(command.watch_interval_s);
      while (std::chrono::steady_clock::now() < until && !gaitopt::program::StopRequested().load())
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  } catch (const std::exception& error) {
    std::cerr << "gaitopt: " << error.what() << "\n";
    return 1;
  }
}

// One trial's samples as CSV, every stored digit kept (17 significant digits round-trip a double). An IMU
// trial's track has no heights (z_m left empty); with imu, its acceleration at the IMU's rate instead.
std::string TraceCsv(const json& answer, bool imu) {
  std::ostringstream out;
  char line[128];
  if (imu) {
    const json& samples = answer.at("imu");
    out << "t_s,accel_z_mps2\n";
    for (std::size_t i = 0; i < samples.at("t_s").size(); ++i) {
      std::snprintf(line, sizeof line, "%.17g,%.17g\n", samples.at("t_s")[i].get<double>(),
                    samples.at("accel_z_mps2")[i].get<double>());
      out << line;
    }
    return out.str();
  }
  const json& trace = answer.at("trace");
  // An IMU trial has no heights, and one without motion capture no track: their fields stay empty.
  const auto field = [](const json& values, std::size_t i, char* text, std::size_t size) {
    text[0] = '\0';
    if (i < values.size()) std::snprintf(text, size, "%.17g", values[i].get<double>());
    return text;
  };
  out << "t_s,z_m,x_m,y_m\n";
  for (std::size_t i = 0; i < trace.at("t_s").size(); ++i) {
    char z[32], x[32], y[32];
    std::snprintf(line, sizeof line, "%.17g,%s,%s,%s\n", trace.at("t_s")[i].get<double>(),
                  field(trace.at("z_m"), i, z, sizeof z), field(trace.at("x_m"), i, x, sizeof x),
                  field(trace.at("y_m"), i, y, sizeof y));
    out << line;
  }
  return out.str();
}

// Asks for the plot's data, draws it and writes the SVG; returns the exit status.
int WritePlot(const gaitopt::program::ProgramOptions& program, const CliOptions& cli, const Command& command,
              const Request& request) {
  try {
    Result<json> answer = Ask(program, cli, request.verb, request.body);
    if (!answer.ok()) {
      std::cerr << "gaitopt: " << answer.message() << "\n";
      return 1;
    }
    Result<gaitopt::plot::Figure> figure = Status::Internal("no plot");
    std::string name;
    if (*command.plot_trace) {
      figure = gaitopt::plot::TraceFigure(*answer);
      name = "trial-" + std::to_string(command.trial_id) + "-trace.svg";
    } else if (*command.plot_fft && command.compare_id > 0) {
      Result<json> other = Ask(program, cli, "trace", json{{"trial_id", command.compare_id}});
      if (!other.ok()) {
        std::cerr << "gaitopt: " << other.message() << "\n";
        return 1;
      }
      figure = gaitopt::plot::FftFigure(*answer, &*other);
      name = "trial-" + std::to_string(command.trial_id) + "-vs-" + std::to_string(command.compare_id) + "-fft.svg";
    } else if (*command.plot_fft) {
      figure = gaitopt::plot::FftFigure(*answer);
      name = "trial-" + std::to_string(command.trial_id) + "-fft.svg";
    } else if (*command.plot_regret) {
      figure = gaitopt::plot::RegretFigure(*answer);
      name = command.name + "-regret.svg";
    } else if (*command.plot_posterior) {
      figure = gaitopt::plot::PosteriorFigure(*answer, command.heat_x, command.heat_y);
      name = command.name + "-posterior.svg";
    } else if (*command.plot_parallel) {
      Result<json> study = Ask(program, cli, "study.show", json{{"name", command.name}});
      if (!study.ok()) {
        std::cerr << "gaitopt: " << study.message() << "\n";
        return 1;
      }
      figure = gaitopt::plot::ParallelFigure(*answer, *study);
      name = command.name + "-parallel.svg";
    } else {
      figure = gaitopt::plot::HistoryFigure(*answer);
      name = command.name + "-history.svg";
    }
    if (!figure.ok()) {
      std::cerr << "gaitopt: " << figure.message() << "\n";
      return 1;
    }
    const std::string path = command.output.empty() ? name : command.output;
    std::ofstream file(path, std::ios::binary | std::ios::trunc);
    file << gaitopt::plot::RenderSvg(*figure);
    file.close();
    if (!file) {
      std::cerr << "gaitopt: cannot write " << path << "\n";
      return 1;
    }
    std::cout << "wrote " << path << "\n";
  } catch (const std::exception& error) {
    std::cerr << "gaitopt: " << error.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gaitopt: create gait-optimisation studies and read their history"};
  gaitopt::program::ProgramOptions program;
  CliOptions cli;
  Command command;
  AddCommandLine(app, &program, &cli, &command);
  if (int status = gaitopt::program::ParseCommandLine(app, argc, argv); status >= 0) return status;
  gaitopt::program::SetupLogging("gaitopt", program.log_level);

  Result<Request> request = RequestOf(app, command, cli);
  if (!request.ok()) {
    std::cerr << "gaitopt: " << request.message() << "\n";
    return 1;
  }
  if (*command.plot) return WritePlot(program, cli, command, *request);
  if (*command.validate) return ValidateStudyFile(command.study_file, cli.json_output);
  if (*command.watch) return Watch(program, cli, command);
  return AskAndPrint(program, cli, *request);
}
