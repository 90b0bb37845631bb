// The web dashboard: a read-only view of a gaitopt database over HTTP (cpp-httplib), for gaitopt-web.
//
// Pages (HTML shells drawn by static/dashboard.js): "/" the study list, "/study?name=N" a live study page
// (progress, running trials, agents, every trial, and the plots of plot/), "/trial?id=T" a trial with its
// trace and spectrum. Data: "/api/studies", "/api/study?name=", "/api/trials?name=", "/api/agents",
// "/api/events?name=", "/api/trial?id=", "/api/trace?id=" (the query answers of query/, as the command
// line's --json gives them); "/plot/{trace,fft,history,regret,posterior,parallel}.svg?name=|id=" (fft also
// &compare=ID). "/live[?name=N]" is a server-sent event stream: an "update" event, with the study's show
// answer (or the study list), when the stream opens and whenever the database changes (PRAGMA data_version,
// polled), and a comment line every 15 s so proxies keep it open. Each stream holds one of the 16 server
// threads; a 13th concurrent stream is answered 503.
//
// Read-only: the database is opened read-only, and every method but GET and HEAD is answered 405. A
// dashboard bound to an address other than loopback needs a token: a request must carry it as
// "Authorization: Bearer T", "?token=T" (answered with a session cookie, so the page's own requests carry
// it) or that cookie, else 401.
#pragma once

#include <memory>
#include <string>

#include "gait/status.h"

namespace gaitopt::web {

struct DashboardOptions {
  std::string db_path;
  std::string host = "127.0.0.1";
  int port = 8080;     // 0: any free port
  std::string token;   // needed unless host is a loopback address
  int poll_ms = 250;   // how often a live stream looks for a change
};

// 127.0.0.0/8, ::1 and "localhost".
bool IsLoopback(const std::string& host);

// Ok, or what is wrong: no database, a port outside 0-65535, a non-loopback host without a token of at
// least 16 characters.
Status ValidateOptions(const DashboardOptions& options);

class Dashboard {
 public:
  // Opens the database read-only; fails when it is missing or not a gaitopt database of this version.
  static Result<std::unique_ptr<Dashboard>> Open(const DashboardOptions& options);
  ~Dashboard();
  Dashboard(const Dashboard&) = delete;
  Dashboard& operator=(const Dashboard&) = delete;

  // Binds the listening socket; returns the port (the one chosen when options.port is 0).
  Result<int> Bind();
  // Serves until Stop(); false when serving failed.
  bool Serve();
  // Stops serving and ends the live streams; callable from another thread.
  void Stop();

 private:
  struct Impl;
  explicit Dashboard(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace gaitopt::web
