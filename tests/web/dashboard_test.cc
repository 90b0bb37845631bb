// The dashboard's HTTP surface, served from a real database file on an ephemeral loopback port and read
// with cpp-httplib's client: pages escape what the URL brings, data and plots come from the query
// answers, everything but GET is refused, the token is asked for, and a live stream sends an update when
// the database changes.
#include "web/dashboard.h"

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "server/control_verbs.h"
#include "server/scheduler.h"
#include "storage/server_store.h"

namespace gaitopt::web {
namespace {

using nlohmann::json;

constexpr std::int64_t kNow = 1'700'000'000'000;

TEST(DashboardOptions, AnAddressBeyondLoopbackNeedsALongToken) {
  EXPECT_TRUE(IsLoopback("127.0.0.1"));
  EXPECT_TRUE(IsLoopback("127.3.2.1"));
  EXPECT_TRUE(IsLoopback("::1"));
  EXPECT_TRUE(IsLoopback("localhost"));
  EXPECT_FALSE(IsLoopback("0.0.0.0"));
  EXPECT_FALSE(IsLoopback("192.168.1.7"));
  DashboardOptions options;
  options.db_path = "x.db";
  EXPECT_TRUE(ValidateOptions(options).ok());
  options.host = "0.0.0.0";
  EXPECT_NE(ValidateOptions(options).message().find("is not a loopback address"), std::string::npos);
  options.token = "short";
  EXPECT_FALSE(ValidateOptions(options).ok());
  options.token = "a-token-of-twenty-chars";
  EXPECT_TRUE(ValidateOptions(options).ok());
  options.port = 70000;
  EXPECT_EQ(ValidateOptions(options).message(), "--listen: port 70000 is outside 0-65535");
  options.port = 8080;
  options.db_path.clear();
  EXPECT_EQ(ValidateOptions(options).message(), "--db: the database file to show is required");
}

class DashboardTest : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = std::filesystem::temp_directory_path() / ("gaitopt-web-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(folder_);
    db_path_ = (folder_ / "server.db").string();
    Result<std::unique_ptr<storage::ServerStore>> store =
        storage::ServerStore::Open(db_path_, storage::OpenMode::kReadWrite);
    ASSERT_TRUE(store.ok()) << store.message();
    store_ = std::move(store).value();
    scheduler_ = std::make_unique<server::Scheduler>(store_.get());
    json study = json::parse(R"({"name": "watched", "budget": 5, "algorithm": {"name": "random", "seed": 3},
      "space": [{"name": "duty", "lower": 0.2, "upper": 0.8, "steps": 13},
                {"name": "sweep_rad", "lower": 0.3, "upper": 2.5, "steps": 12}],
      "gait": {"frequency_hz": 3.4, "offset_rad": 0.0},
      "trial": {"duration_s": 10, "sample_rate_hz": 100, "settle_s": 2, "lease_grace_s": 5}})");
    ASSERT_TRUE(Control("study.create", {{"study", study}}).ok());
  }

  void TearDown() override {
    StopServing();
    store_.reset();
    std::filesystem::remove_all(folder_);
  }

  Result<json> Control(const std::string& verb, const json& body) {
    return server::AnswerControl(scheduler_.get(), store_.get(), verb, body.dump(), kNow, "test");
  }

  // Serves the database on a free loopback port; returns a client of it.
  std::unique_ptr<httplib::Client> Serve(const std::string& token = "") {
    DashboardOptions options;
    options.db_path = db_path_;
    options.port = 0;
    options.token = token;
    options.poll_ms = 20;
    Result<std::unique_ptr<Dashboard>> dashboard = Dashboard::Open(options);
    EXPECT_TRUE(dashboard.ok()) << dashboard.message();
    if (!dashboard.ok()) return nullptr;
    dashboard_ = std::move(dashboard).value();
    Result<int> port = dashboard_->Bind();
    EXPECT_TRUE(port.ok()) << port.message();
    if (!port.ok()) return nullptr;
    serving_ = std::thread([this] { dashboard_->Serve(); });
    auto client = std::make_unique<httplib::Client>("127.0.0.1", *port);
    client->set_read_timeout(10, 0);
    return client;
  }

  void StopServing() {
    if (dashboard_) dashboard_->Stop();
    if (serving_.joinable()) serving_.join();
    dashboard_.reset();
  }

  std::filesystem::path folder_;
  std::string db_path_;
  std::unique_ptr<storage::ServerStore> store_;
  std::unique_ptr<server::Scheduler> scheduler_;
  std::unique_ptr<Dashboard> dashboard_;
  std::thread serving_;
};

TEST_F(DashboardTest, PagesEscapeTheNameTheUrlBringsAndCarryASecurityPolicy) {
  std::unique_ptr<httplib::Client> client = Serve();
  ASSERT_TRUE(client);
  httplib::Result page = client->Get("/study?name=%3Cscript%3Ealert(1)%3C%2Fscript%3E%22");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("data-name=\"&lt;script&gt;alert(1)&lt;/script&gt;&quot;\""), std::string::npos)
      << page->body;
  EXPECT_EQ(page->body.find("<script>alert"), std::string::npos);
  EXPECT_NE(page->get_header_value("Content-Security-Policy").find("script-src 'self'"), std::string::npos);
  EXPECT_EQ(client->Get("/study")->status, 400);
  EXPECT_EQ(client->Get("/trial?id=abc")->status, 400);
  httplib::Result script = client->Get("/static/dashboard.js");
  ASSERT_TRUE(script);
  EXPECT_NE(script->body.find("EventSource"), std::string::npos);
  EXPECT_EQ(client->Get("/no/such/page")->status, 404);
}

TEST_F(DashboardTest, DataAndPlotsAreTheQueryAnswersAndEverythingButGetIsRefused) {
  ASSERT_TRUE(Control("study.tell", {{"name", "watched"}, {"gait", {{"duty", 0.5}, {"sweep_rad", 1.3}}}, {"cost", -7.5}}).ok());
  std::unique_ptr<httplib::Client> client = Serve();
  ASSERT_TRUE(client);
  httplib::Result trials = client->Get("/api/trials?name=watched");
  ASSERT_TRUE(trials);
  EXPECT_EQ(trials->status, 200);
  const json answer = json::parse(trials->body);
  ASSERT_EQ(answer.at("trials").size(), 1u);
  EXPECT_EQ(answer.at("trials")[0].at("cost"), -7.5);
  EXPECT_EQ(answer.at("trials")[0].at("source"), "manual");
  httplib::Result trial = client->Get("/api/trial?id=" + answer.at("trials")[0].at("id").dump());
  ASSERT_TRUE(trial);
  EXPECT_EQ(json::parse(trial->body).at("has_trace"), false);
  httplib::Result missing = client->Get("/api/study?name=nosuch");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(json::parse(missing->body).at("error"), "no study named 'nosuch'");
  httplib::Result history = client->Get("/plot/history.svg?name=watched");
  ASSERT_TRUE(history);
  EXPECT_EQ(history->status, 200);
  EXPECT_EQ(history->get_header_value("Content-Type"), "image/svg+xml");
  EXPECT_NE(history->body.find("<title>Cost per trial of study watched</title>"), std::string::npos);
  EXPECT_EQ(client->Get("/plot/fft.svg")->status, 400);
  httplib::Result no_trace = client->Get("/plot/trace.svg?id=" + answer.at("trials")[0].at("id").dump());
  ASSERT_TRUE(no_trace);
  EXPECT_EQ(no_trace->status, 404);
  const auto expect_refused = [](const httplib::Result& refused) {
    ASSERT_TRUE(refused);
    EXPECT_EQ(refused->status, 405);
    EXPECT_EQ(refused->get_header_value("Allow"), "GET, HEAD");
  };
  expect_refused(client->Post("/api/studies", "{}", "application/json"));
  expect_refused(client->Put("/study?name=watched", "", "text/plain"));
  expect_refused(client->Delete("/"));
}

TEST_F(DashboardTest, ATokenIsAskedForAndASessionCookieIsGivenForIt) {
  const std::string token = "0123456789abcdef-token";
  std::unique_ptr<httplib::Client> client = Serve(token);
  ASSERT_TRUE(client);
  EXPECT_EQ(client->Get("/api/studies")->status, 401);
  EXPECT_EQ(client->Get("/api/studies?token=0123456789abcdef-tokem")->status, 401);
  httplib::Result with_query = client->Get("/api/studies?token=" + token);
  ASSERT_TRUE(with_query);
  EXPECT_EQ(with_query->status, 200);
  EXPECT_NE(with_query->get_header_value("Set-Cookie").find("gaitopt_token=" + token + "; HttpOnly; SameSite=Strict"),
            std::string::npos);
  EXPECT_EQ(client->Get("/api/studies", {{"Authorization", "Bearer " + token}})->status, 200);
  EXPECT_EQ(client->Get("/api/studies", {{"Cookie", "theme=dark; gaitopt_token=" + token}})->status, 200);
  EXPECT_EQ(client->Get("/api/studies", {{"Authorization", "Bearer " + token + "x"}})->status, 401);
}

TEST_F(DashboardTest, ALiveStreamSendsAnUpdateWhenTheDatabaseChanges) {
  std::unique_ptr<httplib::Client> client = Serve();
  ASSERT_TRUE(client);
  std::vector<json> updates;
  std::string buffer;
  std::atomic<bool> told{false};
  std::thread writer;
  httplib::Result stream = client->Get("/live?name=watched", [&](const char* data, std::size_t length) {
    buffer.append(data, length);
    for (std::size_t end = buffer.find("\n\n"); end != std::string::npos; end = buffer.find("\n\n")) {
      const std::string event = buffer.substr(0, end);
      buffer.erase(0, end + 2);
      const std::size_t data_at = event.find("data: ");
      if (event.rfind("event: update", 0) == 0 && data_at != std::string::npos)
        updates.push_back(json::parse(event.substr(data_at + 6)));
    }
    if (updates.size() == 1 && !told.exchange(true))  // the first update is the state when the stream opens
      writer = std::thread([this] {
        (void)Control("study.tell", {{"name", "watched"}, {"gait", {{"duty", 0.4}, {"sweep_rad", 1.0}}}, {"cost", -2}});
      });
    return updates.size() < 2;
  });
  if (writer.joinable()) writer.join();
  ASSERT_EQ(updates.size(), 2u);
  EXPECT_EQ(updates[0].at("study").at("progress").at("completed"), 0);
  EXPECT_EQ(updates[1].at("study").at("progress").at("completed"), 1);
  EXPECT_NE(updates[0].at("version"), updates[1].at("version"));
}

}  // namespace
}  // namespace gaitopt::web
