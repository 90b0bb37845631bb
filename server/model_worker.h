// The server's model worker: one thread that runs optimisers' ModelJobs (a ucl refit and rebuild) off the
// loop, in the order they were submitted, and hands their results back to the loop, which installs them
// (Scheduler::PollModelWork). The loop never waits for it: it goes on serving from the model it has.
//
// Thread-safe: Submit and TakeFinished are called by the loop, the work runs on the worker's thread, and
// `on_finished` is called there after each job (the service wakes its waitset with it).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/optimizer.h"

namespace gaitopt::server {

class ModelWorker {
 public:
  explicit ModelWorker(std::function<void()> on_finished = {});
  // Stops after the job running now; jobs not started are dropped.
  ~ModelWorker();
  ModelWorker(const ModelWorker&) = delete;
  ModelWorker& operator=(const ModelWorker&) = delete;

  struct Finished {
    std::int64_t study_id = 0;
    std::uint64_t generation = 0;  // the optimiser instance it was taken from (Scheduler's count)
    int version = 0;
    std::unique_ptr<ModelUpdate> update;  // null when the work threw
    std::string error;
    double seconds = 0.0;
  };
  void Submit(std::int64_t study_id, std::uint64_t generation, ModelJob job);
  std::vector<Finished> TakeFinished();
  // Jobs submitted and not yet taken back finished (running, queued or finished but not taken).
  int Outstanding() const;

 private:
  struct Queued {
    std::int64_t study_id;
    std::uint64_t generation;
    ModelJob job;
  };
  void Loop();

  std::function<void()> on_finished_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Queued> queue_;
  std::vector<Finished> finished_;
  int running_ = 0;
  bool stopping_ = false;
  std::thread thread_;  // last: started once everything above exists
};

}  // namespace gaitopt::server
