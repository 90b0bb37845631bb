// What every gaitopt program shares at its edge: the DDS options (--domain, --dds-config, --log-level,
// --version), usage errors as exit status 2, logging to stderr, and stop signals. Header-only; used by each
// main(). Kept out of the wire library, so code that only speaks DDS pulls in neither CLI11 nor spdlog.
#pragma once

#include <CLI/CLI.hpp>
#include <dds/version.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "gait/did_you_mean.h"
#include "gaitopt_git_commit.h"  // generated: GAITOPT_GIT_COMMIT

namespace gaitopt::program {

struct ProgramOptions {
  int domain_id = 0;
  std::string dds_config;
  std::string log_level = "info";
};

// The program's name as it was run (argv[0] without its folder), for --version and messages.
inline std::string& ProgramName() {
  static std::string name = "gaitopt";
  return name;
}

// "gaitopt 0.1.0 (git 1a2b3c4d5e6f, Cyclone DDS 0.10.2)": what --version prints.
inline std::string VersionText() {
  return ProgramName() + " " + GAITOPT_VERSION + " (git " + GAITOPT_GIT_COMMIT + ", Cyclone DDS " + DDS_VERSION + ")";
}

// Adds --domain (default $GAITOPT_DOMAIN or 0), --dds-config (default $CYCLONEDDS_URI), --log-level and
// --version to a command line.
inline void AddProgramOptions(CLI::App& app, ProgramOptions* options) {
  if (const char* domain = std::getenv("GAITOPT_DOMAIN")) options->domain_id = std::atoi(domain);
  if (const char* uri = std::getenv("CYCLONEDDS_URI")) options->dds_config = uri;
  app.add_option("--domain", options->domain_id, "DDS domain id (default $GAITOPT_DOMAIN or 0)")
      ->check(CLI::Range(0, 232));
  app.add_option("--dds-config", options->dds_config,
                 "Cyclone DDS configuration URI, e.g. file://deploy/dds/loopback.xml (default $CYCLONEDDS_URI)");
  app.add_option("--log-level", options->log_level, "trace, debug, info, warn, error or off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  app.set_version_flag("--version", [] { return VersionText(); });
}

namespace detail {

// The subcommands given, outermost first (the app itself first).
inline std::vector<const CLI::App*> ChosenChain(const CLI::App& app) {
  std::vector<const CLI::App*> chain{&app};
  while (!chain.back()->get_subcommands().empty()) chain.push_back(chain.back()->get_subcommands().front());
  return chain;
}

// What a word not understood may have meant: a subcommand of the innermost command given, or a flag of
// any command given (the outer ones' flags fall through).
inline std::string Suggestion(const std::vector<const CLI::App*>& chain, const std::string& word) {
  std::vector<std::string> candidates;
  if (word.rfind("-", 0) == 0) {
    for (const CLI::App* command : chain)
      for (const CLI::Option* option : command->get_options())
        for (const std::string& name : option->get_lnames()) candidates.push_back("--" + name);
  } else {
    for (const CLI::App* sub : chain.back()->get_subcommands({})) candidates.push_back(sub->get_name());
  }
  return DidYouMean(word, candidates);
}

}  // namespace detail

// Parses the command line. Returns -1 to go on; otherwise the exit status: 0 after --help or
// --version, 2 for a usage error, with the message printed by CLI11 and, for a word it did not
// understand, what was probably meant. A command that needs a subcommand, given none, lists them.
inline int ParseCommandLine(CLI::App& app, int argc, char** argv) {
  if (argc > 0 && argv[0] != nullptr) {
    const std::string path = argv[0];
    ProgramName() = path.substr(path.find_last_of('/') + 1);
  }
  try {
    app.parse(argc, argv);
    return -1;
  } catch (const CLI::Success& success) {
    return app.exit(success);
  } catch (const CLI::ParseError& error) {
    const std::vector<const CLI::App*> chain = detail::ChosenChain(app);
    const CLI::App* innermost = chain.back();
    std::vector<std::string> extras = innermost->remaining();
    if (extras.empty()) extras = app.remaining();
    if (!extras.empty()) {
      const std::string& word = extras.front();
      std::cerr << ProgramName() << ": '" << word << "' is not " << (word.rfind("-", 0) == 0 ? "an option" : "a command")
                << (innermost == &app ? std::string() : " of '" + innermost->get_name() + "'")
                << detail::Suggestion(chain, word) << " (see " << ProgramName() << " --help)\n";
      return 2;
    }
    if (dynamic_cast<const CLI::RequiredError*>(&error) != nullptr && !innermost->get_subcommands({}).empty() &&
        innermost->get_subcommands().empty()) {
      // No subcommand given: say which there are.
      std::cerr << innermost->help();
      return 2;
    }
    app.exit(error);
    return 2;
  }
}

// Logs go to stderr, so stdout carries only a program's output.
inline void SetupLogging(const std::string& name, const std::string& level) {
  auto logger = spdlog::stderr_color_mt(name);
  logger->set_level(spdlog::level::from_str(level));
  logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %n %^%l%$: %v");
  spdlog::set_default_logger(logger);
}

// Set by SIGINT/SIGTERM; long-running loops poll it.
inline std::atomic<bool>& StopRequested() {
  static std::atomic<bool> stop{false};
  return stop;
}

inline void InstallStopSignals() {
  auto handler = [](int) { StopRequested().store(true); };
  std::signal(SIGINT, handler);
  std::signal(SIGTERM, handler);
}

}  // namespace gaitopt::program
