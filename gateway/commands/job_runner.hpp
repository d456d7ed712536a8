// gateway/commands/job_runner.hpp — where the state machine runs its slow work (fits, saves):
// off the sampling path and off the event loop. WorkerThread is the real one; tests may run
// jobs by hand to make "busy" deterministic.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace agw::gateway::commands {

class JobRunner {
 public:
  virtual ~JobRunner() = default;
  /// Runs `job` later on another thread (or when a test says so). Never on the caller's stack.
  virtual void submit(std::function<void()> job) = 0;
};

/// One background thread, jobs in submission order. The destructor finishes the running and
/// queued jobs, then joins.
class WorkerThread final : public JobRunner {
 public:
  WorkerThread();
  ~WorkerThread() override;
  WorkerThread(const WorkerThread&) = delete;
  WorkerThread& operator=(const WorkerThread&) = delete;

  void submit(std::function<void()> job) override;

 private:
  void run();
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> jobs_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace agw::gateway::commands
