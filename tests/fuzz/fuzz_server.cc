#include "tests/fuzz/fuzz_server.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace gaitopt::fuzz {

std::string FuzzStudyJson(const std::string& name, bool imu) {
  nlohmann::json study{
      {"name", name},
      {"algorithm", {{"name", "random"}, {"seed", 3}}},
      {"budget", 100000},
      {"space", {{{"name", "duty"}, {"lower", 0.2}, {"upper", 0.8}, {"steps", 5}},
                 {{"name", "sweep_rad"}, {"lower", 0.3}, {"upper", 2.5}, {"steps", 5}}}},
      {"gait", {{"frequency_hz", 3.0}, {"offset_rad", 0.0}}},
      {"trial", {{"duration_s", 2.0}, {"sample_rate_hz", 50.0}, {"settle_s", 0.5}, {"lease_grace_s", 5.0}}},
  };
  if (imu) study["cost"] = {{"height_source", "imu"}};
  return study.dump();
}

FuzzServer::FuzzServer() {
  char pattern[] = "/tmp/gaitopt-fuzz-XXXXXX";
  if (mkdtemp(pattern) == nullptr) std::abort();
  dir_ = pattern;
  Result<std::unique_ptr<storage::ServerStore>> store =
      storage::ServerStore::Open(dir_ + "/fuzz.db", storage::OpenMode::kReadWrite);
  if (!store.ok()) {
    std::fprintf(stderr, "fuzz server: %s\n", store.message().c_str());
    std::abort();
  }
  store_ = std::move(store).value();
  scheduler_ = std::make_unique<server::Scheduler>(store_.get());
  if (!scheduler_->Load(Now()).ok()) std::abort();
  CreateStudy(false);
  CreateStudy(true);
}

FuzzServer::~FuzzServer() {
  scheduler_.reset();
  store_.reset();
  std::error_code ignored;
  std::filesystem::remove_all(dir_, ignored);
}

void FuzzServer::CreateStudy(bool imu) {
  std::string& study = imu ? imu_study_ : study_;
  study = (imu ? "fuzz-imu-" : "fuzz-") + std::to_string(++studies_made_);
  Result<storage::StudyRow> created = scheduler_->CreateStudy(FuzzStudyJson(study, imu), Now());
  if (!created.ok()) {
    std::fprintf(stderr, "fuzz server: %s\n", created.message().c_str());
    std::abort();
  }
}

std::optional<storage::TrialRow> FuzzServer::IssueTrial(bool imu) {
  for (int attempt = 0; attempt < 2; ++attempt) {
    server::WorkDecision decision = scheduler_->RequestWork("fuzz", study(imu), ++request_seq_, Now());
    if (decision.status == server::WorkStatus::kRun) return decision.trial;
    if (decision.status != server::WorkStatus::kStudyComplete) return std::nullopt;
    CreateStudy(imu);
  }
  return std::nullopt;
}

}  // namespace gaitopt::fuzz
