#include "web/dashboard.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "plot/plots.h"
#include "plot/svg.h"
#include "query/study_file.h"
#include "web/assets.h"

namespace gaitopt::web {

using nlohmann::json;

namespace {

constexpr const char* kSessionCookie = "gaitopt_token";
constexpr auto kKeepAlive = std::chrono::seconds(15);
constexpr int kThreads = 16;
// Each live stream keeps a thread: at most this many at once, so pages and plots still get threads.
constexpr int kMaxLiveStreams = 12;

// Equal strings, in a time that does not depend on where they first differ (the length is not secret).
bool SameToken(const std::string& given, const std::string& token) {
  if (given.size() != token.size()) return false;
  unsigned char differ = 0;
  for (std::size_t i = 0; i < token.size(); ++i) differ |= static_cast<unsigned char>(given[i] ^ token[i]);
  return differ == 0;
}

// The value of cookie `name` in a Cookie header, or "".
std::string CookieValue(const std::string& header, const std::string& name) {
  std::size_t start = 0;
  while (start < header.size()) {
    std::size_t end = header.find(';', start);
    if (end == std::string::npos) end = header.size();
    std::string part = header.substr(start, end - start);
    part.erase(0, part.find_first_not_of(' '));
    if (part.rfind(name + "=", 0) == 0) return part.substr(name.size() + 1);
    start = end + 1;
  }
  return "";
}

int HttpStatusOf(const Status& status) {
  switch (status.code()) {
    case StatusCode::kNotFound: return 404;
    case StatusCode::kInvalidArgument: return 400;
    case StatusCode::kFailedPrecondition: return 409;
    default: return 500;
  }
}

void SetSecurityHeaders(httplib::Response& res) {
  res.set_header("Content-Security-Policy",
                 "default-src 'self'; img-src 'self'; style-src 'self'; script-src 'self'; connect-src 'self'; "
                 "frame-ancestors 'none'");
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_header("Referrer-Policy", "no-referrer");
  res.set_header("Cache-Control", "no-store");
}

void SendError(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(json{{"error", message}}.dump(), "application/json");
}

// The page shell: dashboard.js draws it from data-page and its data-* attributes.
std::string PageHtml(const std::string& title, const std::string& page, const std::string& attributes) {
  return "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + plot::Escape(title) +
         " - gaitopt</title>\n<link rel=\"stylesheet\" href=\"/static/dashboard.css\">\n</head>\n<body data-page=\"" +
         page + "\"" + attributes +
         ">\n<header><a href=\"/\">gaitopt</a><span id=\"live\" class=\"live\">connecting...</span></header>\n"
         "<main id=\"main\"><p>loading...</p></main>\n<script src=\"/static/dashboard.js\"></script>\n</body>\n</html>\n";
}

// A positive integer query parameter, or 0.
std::int64_t PositiveParam(const httplib::Request& req, const char* key) {
  if (!req.has_param(key)) return 0;
  const std::string text = req.get_param_value(key);
  if (text.empty() || text.size() > 18 || text.find_first_not_of("0123456789") != std::string::npos) return 0;
  return std::stoll(text);
}

}  // namespace

bool IsLoopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

Status ValidateOptions(const DashboardOptions& options) {
  if (options.db_path.empty()) return Status::InvalidArgument("--db: the database file to show is required");
  if (options.port < 0 || options.port > 65535)
    return Status::InvalidArgument("--listen: port " + std::to_string(options.port) + " is outside 0-65535");
  if (options.host.empty()) return Status::InvalidArgument("--listen: no address given");
  if (!IsLoopback(options.host) && options.token.size() < 16)
    return Status::InvalidArgument(
        "--listen " + options.host + " is not a loopback address: anyone who can reach it could read every trial; "
        "give a token of at least 16 characters (--token-file FILE or $GAITOPT_WEB_TOKEN)");
  if (options.poll_ms < 10 || options.poll_ms > 60'000) return Status::InvalidArgument("poll interval must be 10-60000 ms");
  return Status::Ok();
}

struct Dashboard::Impl {
  DashboardOptions options;
  std::unique_ptr<query::StudyFile> file;
  std::mutex file_mutex;  // one SQLite connection, many server threads
  httplib::Server server;
  std::atomic<bool> stopping{false};
  std::atomic<int> live_streams{0};

  Result<json> Answer(const std::string& verb, const json& body) {
    std::lock_guard<std::mutex> lock(file_mutex);
    return file->Answer(verb, body);
  }

  Result<std::int64_t> DataVersion() {
    std::lock_guard<std::mutex> lock(file_mutex);
    return file->DataVersion();
  }

  // Whether the request may see the dashboard; answers 401 when not.
  bool Authorised(const httplib::Request& req, httplib::Response& res) {
    if (options.token.empty()) return true;
    const std::string bearer = "Bearer ";
    const std::string authorization = req.get_header_value("Authorization");
    if (authorization.rfind(bearer, 0) == 0 && SameToken(authorization.substr(bearer.size()), options.token)) return true;
    if (SameToken(CookieValue(req.get_header_value("Cookie"), kSessionCookie), options.token)) return true;
    if (req.has_param("token") && SameToken(req.get_param_value("token"), options.token)) {
      res.set_header("Set-Cookie", std::string(kSessionCookie) + "=" + options.token +
                                       "; HttpOnly; SameSite=Strict; Path=/");
      return true;
    }
    SendError(res, 401, "this dashboard needs its token: open it as /?token=TOKEN");
    return false;
  }

  void Json(httplib::Response& res, const std::string& verb, const json& body) {
    Result<json> answer = Answer(verb, body);
    if (!answer.ok()) return SendError(res, HttpStatusOf(answer.status()), answer.message());
    res.set_content(answer->dump(), "application/json");
  }

  void Plot(const httplib::Request& req, httplib::Response& res, const std::string& kind) {
    const std::string name = req.has_param("name") ? req.get_param_value("name") : "";
    const std::int64_t id = PositiveParam(req, "id");
    const bool of_trial = kind == "trace" || kind == "fft";
    if (of_trial && id == 0) return SendError(res, 400, "plot " + kind + ": needs ?id=TRIAL_ID");
    if (!of_trial && name.empty()) return SendError(res, 400, "plot " + kind + ": needs ?name=STUDY");
    Result<plot::Figure> figure = Status::Internal("no plot");
    if (of_trial) {
      Result<json> trace = Answer("trace", json{{"trial_id", id}});
      if (!trace.ok()) return SendError(res, HttpStatusOf(trace.status()), trace.message());
      if (kind == "trace") {
        figure = plot::TraceFigure(*trace);
      } else if (const std::int64_t other_id = PositiveParam(req, "compare"); other_id > 0) {
        Result<json> other = Answer("trace", json{{"trial_id", other_id}});
        if (!other.ok()) return SendError(res, HttpStatusOf(other.status()), other.message());
        figure = plot::FftFigure(*trace, &*other);
      } else {
        figure = plot::FftFigure(*trace);
      }
    } else if (kind == "regret") {
      Result<json> regret = Answer("regret", json{{"name", name}});
      if (!regret.ok()) return SendError(res, HttpStatusOf(regret.status()), regret.message());
      figure = plot::RegretFigure(*regret);
    } else if (kind == "posterior") {
      Result<json> posterior = Answer("posterior", json{{"name", name}, {"all", true}});
      if (!posterior.ok()) return SendError(res, HttpStatusOf(posterior.status()), posterior.message());
      figure = plot::PosteriorFigure(*posterior, req.has_param("x") ? req.get_param_value("x") : "",
                                     req.has_param("y") ? req.get_param_value("y") : "");
    } else {
      Result<json> trials = Answer("trials", json{{"name", name}});
      if (!trials.ok()) return SendError(res, HttpStatusOf(trials.status()), trials.message());
      if (kind == "parallel") {
        Result<json> study = Answer("study.show", json{{"name", name}});
        if (!study.ok()) return SendError(res, HttpStatusOf(study.status()), study.message());
        figure = plot::ParallelFigure(*trials, *study);
      } else {
        figure = plot::HistoryFigure(*trials);
      }
    }
    if (!figure.ok()) return SendError(res, HttpStatusOf(figure.status()), figure.message());
    res.set_content(plot::RenderSvg(*figure), "image/svg+xml");
  }

  // The "update" payload of a live stream: the study's show answer, or the study list.
  std::string Update(const std::string& name, std::int64_t version) {
    Result<json> answer = name.empty() ? Answer("study.list", json{{"all", true}}) : Answer("study.show", json{{"name", name}});
    json payload = answer.ok() ? *answer : json{{"error", answer.message()}};
    payload["version"] = version;
    return "event: update\ndata: " + payload.dump() + "\n\n";
  }

  void Live(const httplib::Request& req, httplib::Response& res) {
    const std::string name = req.has_param("name") ? req.get_param_value("name") : "";
    struct Stream {
      std::optional<std::int64_t> sent_version;
      std::chrono::steady_clock::time_point last_write = std::chrono::steady_clock::now();
    };
    if (live_streams.fetch_add(1) >= kMaxLiveStreams) {
      live_streams.fetch_sub(1);
      res.set_header("Retry-After", "10");
      return SendError(res, 503, "too many live pages are open (" + std::to_string(kMaxLiveStreams) +
                                     "); close one, or reload later");
    }
    auto stream = std::make_shared<Stream>();
    res.set_header("X-Accel-Buffering", "no");
    res.set_chunked_content_provider("text/event-stream", [this, name, stream](std::size_t, httplib::DataSink& sink) {
      if (stopping.load()) {
        sink.done();
        return false;
      }
      Result<std::int64_t> version = DataVersion();
      const auto now = std::chrono::steady_clock::now();
      std::string text;
      if (version.ok() && stream->sent_version != *version) {
        text = Update(name, *version);
        stream->sent_version = *version;
      } else if (now - stream->last_write > kKeepAlive) {
        text = ": the database has not changed\n\n";
      }
      if (!text.empty()) {
        if (!sink.is_writable() || !sink.write(text.data(), text.size())) return false;
        stream->last_write = now;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(options.poll_ms));
      return !stopping.load();
    }, [this](bool) { live_streams.fetch_sub(1); });
  }

  void Routes() {
    server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      SetSecurityHeaders(res);
      if (req.method != "GET" && req.method != "HEAD") {
        res.set_header("Allow", "GET, HEAD");
        SendError(res, 405, "the dashboard is read-only: use the gaitopt command line to change studies");
        return httplib::Server::HandlerResponse::Handled;
      }
      return Authorised(req, res) ? httplib::Server::HandlerResponse::Unhandled
                                  : httplib::Server::HandlerResponse::Handled;
    });
    server.Get("/", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(PageHtml("studies", "list", ""), "text/html; charset=utf-8");
    });
    server.Get("/study", [](const httplib::Request& req, httplib::Response& res) {
      const std::string name = req.has_param("name") ? req.get_param_value("name") : "";
      if (name.empty()) return SendError(res, 400, "/study needs ?name=STUDY");
      res.set_content(PageHtml("study " + name, "study", " data-name=\"" + plot::Escape(name) + "\""),
                      "text/html; charset=utf-8");
    });
    server.Get("/trial", [](const httplib::Request& req, httplib::Response& res) {
      const std::int64_t id = PositiveParam(req, "id");
      if (id == 0) return SendError(res, 400, "/trial needs ?id=TRIAL_ID");
      res.set_content(PageHtml("trial " + std::to_string(id), "trial", " data-trial=\"" + std::to_string(id) + "\""),
                      "text/html; charset=utf-8");
    });
    server.Get("/static/dashboard.js", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(kDashboardJs, "text/javascript; charset=utf-8");
    });
    server.Get("/static/dashboard.css", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(kDashboardCss, "text/css; charset=utf-8");
    });
    server.Get("/api/studies", [this](const httplib::Request& req, httplib::Response& res) {
      Json(res, "study.list", json{{"all", req.has_param("all") && req.get_param_value("all") == "1"}});
    });
    for (const auto& [path, verb] : {std::pair{"/api/study", "study.show"}, std::pair{"/api/trials", "trials"},
                                     std::pair{"/api/events", "events"}, std::pair{"/api/best", "best"},
                                     std::pair{"/api/posterior", "posterior"}, std::pair{"/api/regret", "regret"}}) {
      server.Get(path, [this, verb = std::string(verb)](const httplib::Request& req, httplib::Response& res) {
        json body = json::object();
        if (req.has_param("name")) body["name"] = req.get_param_value("name");
        if (verb == "posterior") body["all"] = true;
        Json(res, verb, body);
      });
    }
    server.Get("/api/agents", [this](const httplib::Request& req, httplib::Response& res) {
      Json(res, "agents", json{{"all", req.has_param("all") && req.get_param_value("all") == "1"}});
    });
    for (const auto& [path, verb] : {std::pair{"/api/trial", "trial"}, std::pair{"/api/trace", "trace"}}) {
      server.Get(path, [this, verb = std::string(verb)](const httplib::Request& req, httplib::Response& res) {
        const std::int64_t id = PositiveParam(req, "id");
        if (id == 0) return SendError(res, 400, verb + " needs ?id=TRIAL_ID");
        Json(res, verb, json{{"trial_id", id}});
      });
    }
    for (const char* kind : {"trace", "fft", "history", "regret", "posterior", "parallel"}) {
      server.Get(std::string("/plot/") + kind + ".svg",
                 [this, kind = std::string(kind)](const httplib::Request& req, httplib::Response& res) { Plot(req, res, kind); });
    }
    server.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
    server.Get("/live", [this](const httplib::Request& req, httplib::Response& res) { Live(req, res); });
    server.set_error_handler([](const httplib::Request&, httplib::Response& res) {
      if (res.status == 404 && res.body.empty()) SendError(res, 404, "no such page");
    });
  }
};

Dashboard::Dashboard(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Dashboard::~Dashboard() { Stop(); }

Result<std::unique_ptr<Dashboard>> Dashboard::Open(const DashboardOptions& options) {
  if (Status valid = ValidateOptions(options); !valid.ok()) return valid;
  Result<std::unique_ptr<query::StudyFile>> file = query::StudyFile::Open(options.db_path);
  if (!file.ok()) return file.status().Prefixed("--db " + options.db_path + ": ");
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->file = std::move(file).value();
  impl->server.set_keep_alive_timeout(5);
  impl->server.set_payload_max_length(64 * 1024);  // nothing is uploaded to a read-only view
  impl->server.new_task_queue = [] { return new httplib::ThreadPool(kThreads); };
  impl->Routes();
  return std::unique_ptr<Dashboard>(new Dashboard(std::move(impl)));
}

Result<int> Dashboard::Bind() {
  const DashboardOptions& options = impl_->options;
  int port = options.port;
  if (port == 0) {
    port = impl_->server.bind_to_any_port(options.host);
    if (port < 0) port = 0;
  } else if (!impl_->server.bind_to_port(options.host, port)) {
    port = 0;
  }
  if (port == 0)
    return Status::Unavailable("cannot listen on " + options.host + ":" + std::to_string(options.port) +
                               " (address in use, or not an address of this machine)");
  return port;
}

bool Dashboard::Serve() { return impl_->server.listen_after_bind(); }

void Dashboard::Stop() {
  if (!impl_) return;
  impl_->stopping.store(true);
  impl_->server.stop();
}

}  // namespace gaitopt::web
