#pragma once
// The worker pool that runs a sweep's jobs (run_sweep): a fixed set of threads draining a FIFO of
// tasks. Internal to duav_core; the public API is run_sweep's SweepOptions::threads.

#include <functional>
#include <memory>
#include <thread>
#include <vector>

namespace duav::detail {

/// A fixed set of std::thread workers draining a FIFO of tasks.
class ThreadPool {
 public:
  explicit ThreadPool(unsigned threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  void submit(std::function<void()> task);
  /// Blocks until every submitted task has finished; rethrows the first exception a task threw.
  void wait();
  unsigned size() const { return static_cast<unsigned>(workers_.size()); }

 private:
  struct State;
  void work();
  std::unique_ptr<State> state_;
  std::vector<std::thread> workers_;
};

}  // namespace duav::detail
