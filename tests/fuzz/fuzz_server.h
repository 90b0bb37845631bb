// A server without DDS for the fuzz targets: a ServerStore on a file in a fresh temporary folder (removed
// at exit), a Scheduler on it, and a small random-search study whose trials last 2 s at 50 Hz, so that a
// fuzzed trace of the right length reaches validation, scoring and storage; and one like it scored from an
// IMU (cost.height_source "imu"), for results that say they come from one.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "server/scheduler.h"
#include "storage/server_store.h"

namespace gaitopt::fuzz {

class FuzzServer {
 public:
  // Aborts when the store or the study cannot be made: a fuzz target without them tests nothing.
  FuzzServer();
  ~FuzzServer();
  FuzzServer(const FuzzServer&) = delete;
  FuzzServer& operator=(const FuzzServer&) = delete;

  server::Scheduler& scheduler() { return *scheduler_; }
  storage::ServerStore* store() { return store_.get(); }
  // The study trials are issued from (imu: the IMU-scored one); a new one replaces it when it completes.
  const std::string& study(bool imu = false) const { return imu ? imu_study_ : study_; }
  // A trial issued now to agent "fuzz" on study(imu), or nullopt when none could be issued.
  std::optional<storage::TrialRow> IssueTrial(bool imu = false);
  // A fake clock that moves 1 s per call, so leases expire as they would.
  std::int64_t Now() { return now_unix_ms_ += 1000; }

 private:
  void CreateStudy(bool imu);

  std::string dir_;
  std::unique_ptr<storage::ServerStore> store_;
  std::unique_ptr<server::Scheduler> scheduler_;
  std::string study_, imu_study_;
  int studies_made_ = 0;
  std::int64_t request_seq_ = 0;
  std::int64_t now_unix_ms_ = 1'700'000'000'000;
};

// The study file FuzzServer's studies are made from (name filled in; imu: scored from an IMU).
std::string FuzzStudyJson(const std::string& name, bool imu = false);

}  // namespace gaitopt::fuzz
