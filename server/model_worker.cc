#include "server/model_worker.h"

#include <chrono>
#include <exception>
#include <utility>

namespace gaitopt::server {

ModelWorker::ModelWorker(std::function<void()> on_finished)
    : on_finished_(std::move(on_finished)), thread_([this] { Loop(); }) {}

ModelWorker::~ModelWorker() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void ModelWorker::Submit(std::int64_t study_id, std::uint64_t generation, ModelJob job) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back({study_id, generation, std::move(job)});
  }
  wake_.notify_one();
}

std::vector<ModelWorker::Finished> ModelWorker::TakeFinished() {
  std::lock_guard<std::mutex> lock(mutex_);
  return std::exchange(finished_, {});
}

int ModelWorker::Outstanding() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(queue_.size() + finished_.size()) + running_;
}

void ModelWorker::Loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
    if (stopping_) return;
    Queued next = std::move(queue_.front());
    queue_.pop_front();
    ++running_;
    lock.unlock();
    Finished finished{next.study_id, next.generation, next.job.version, nullptr, "", 0.0};
    const auto start = std::chrono::steady_clock::now();
    try {
      finished.update = next.job.work();
    } catch (const std::exception& error) {  // std::bad_alloc of a model too large for the memory left
      finished.error = error.what();
    }
    finished.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    lock.lock();
    --running_;
    finished_.push_back(std::move(finished));
    lock.unlock();
    if (on_finished_) on_finished_();
    lock.lock();
  }
}

}  // namespace gaitopt::server
