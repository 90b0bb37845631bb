// gaitopt-web: the read-only web dashboard over a gaitopt database (web/dashboard.h).
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include "program/program.h"
#include "web/dashboard.h"

namespace {

// "127.0.0.1:8080", "[::1]:8080" or ":8080" (loopback) as host and port.
gaitopt::Status ParseListen(const std::string& text, gaitopt::web::DashboardOptions* options) {
  const std::size_t colon = text.rfind(':');
  if (colon == std::string::npos) return gaitopt::Status::InvalidArgument("--listen " + text + ": expected HOST:PORT");
  std::string host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos)
    return gaitopt::Status::InvalidArgument("--listen " + text + ": the port must be a number 0-65535");
  options->host = host.empty() ? "127.0.0.1" : host;
  options->port = std::stoi(port);
  return gaitopt::Status::Ok();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gaitopt-web: a read-only web dashboard of a gaitopt database: the study list, live study pages "
               "(trials, progress, agents, plots) and trial pages (trace and spectrum)"};
  gaitopt::web::DashboardOptions options;
  std::string listen = "127.0.0.1:8080", token_file;
  app.add_option("--db", options.db_path, "the database file gaitopt-server writes (opened read-only)")->required();
  app.add_option("--listen", listen, "HOST:PORT to serve on (default 127.0.0.1:8080; port 0 picks a free one)");
  app.add_option("--token-file", token_file,
                 "a file holding the access token (needed for an address other than loopback; default "
                 "$GAITOPT_WEB_TOKEN)");
  app.add_option("--poll-ms", options.poll_ms, "how often live pages look for changes, in ms")->check(CLI::Range(10, 60000));
  app.set_version_flag("--version", [] { return gaitopt::program::VersionText(); });
  if (const int exit = gaitopt::program::ParseCommandLine(app, argc, argv); exit >= 0) return exit;

  if (gaitopt::Status parsed = ParseListen(listen, &options); !parsed.ok()) {
    std::cerr << "gaitopt-web: " << parsed.message() << "\n";
    return 2;
  }
  if (!token_file.empty()) {
    std::ifstream in(token_file);
    std::stringstream text;
    text << in.rdbuf();
    if (!in) {
      std::cerr << "gaitopt-web: --token-file " << token_file << ": cannot read it\n";
      return 2;
    }
    options.token = text.str();
    while (!options.token.empty() && std::isspace(static_cast<unsigned char>(options.token.back()))) options.token.pop_back();
  } else if (const char* token = std::getenv("GAITOPT_WEB_TOKEN")) {
    options.token = token;
  }
  if (gaitopt::Status valid = gaitopt::web::ValidateOptions(options); !valid.ok()) {
    std::cerr << "gaitopt-web: " << valid.message() << "\n";
    return 2;
  }
  gaitopt::Result<std::unique_ptr<gaitopt::web::Dashboard>> dashboard = gaitopt::web::Dashboard::Open(options);
  if (!dashboard.ok()) {
    std::cerr << "gaitopt-web: " << dashboard.message() << "\n";
    return 1;
  }
  gaitopt::Result<int> port = (*dashboard)->Bind();
  if (!port.ok()) {
    std::cerr << "gaitopt-web: " << port.message() << "\n";
    return 1;
  }
  const std::string shown = options.host.find(':') != std::string::npos ? "[" + options.host + "]" : options.host;
  std::cout << "gaitopt-web: serving " << options.db_path << " read-only on http://" << shown << ":" << *port << "/"
            << (options.token.empty() ? "" : " (open it as /?token=TOKEN)") << std::endl;
  gaitopt::program::InstallStopSignals();
  std::thread watcher([&dashboard] {
    while (!gaitopt::program::StopRequested().load()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    (*dashboard)->Stop();
  });
  const bool served = (*dashboard)->Serve();
  const bool asked_to_stop = gaitopt::program::StopRequested().exchange(true);
  watcher.join();
  if (!served && !asked_to_stop) {
    std::cerr << "gaitopt-web: serving stopped unexpectedly\n";
    return 1;
  }
  return 0;
}
