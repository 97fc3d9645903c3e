// The sweep's worker pool (thread_pool.hpp).

#include "thread_pool.hpp"

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <utility>

namespace duav::detail {

struct ThreadPool::State {
  std::mutex mutex;
  std::condition_variable task_ready;
  std::condition_variable all_done;
  std::deque<std::function<void()>> tasks;
  std::size_t running = 0;
  bool shutting_down = false;
  std::exception_ptr first_error;
};

ThreadPool::ThreadPool(unsigned threads) : state_(std::make_unique<State>()) {
  const unsigned n = std::max(1u, threads);
  workers_.reserve(n);
  for (unsigned i = 0; i < n; ++i) workers_.emplace_back([this] { work(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->shutting_down = true;
  }
  state_->task_ready.notify_all();
  for (auto& w : workers_) w.join();
}

void ThreadPool::submit(std::function<void()> task) {
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->tasks.push_back(std::move(task));
  }
  state_->task_ready.notify_one();
}

void ThreadPool::wait() {
  std::unique_lock<std::mutex> lock(state_->mutex);
  state_->all_done.wait(lock, [&] { return state_->tasks.empty() && state_->running == 0; });
  if (state_->first_error) {
    auto e = state_->first_error;
    state_->first_error = nullptr;
    std::rethrow_exception(e);
  }
}

void ThreadPool::work() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock<std::mutex> lock(state_->mutex);
      state_->task_ready.wait(lock,
                              [&] { return state_->shutting_down || !state_->tasks.empty(); });
      if (state_->tasks.empty()) return;  // shutting down with nothing left
      task = std::move(state_->tasks.front());
      state_->tasks.pop_front();
      ++state_->running;
    }
    try {
      task();
    } catch (...) {
      std::lock_guard<std::mutex> lock(state_->mutex);
      if (!state_->first_error) state_->first_error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(state_->mutex);
      --state_->running;
      if (state_->tasks.empty() && state_->running == 0) state_->all_done.notify_all();
    }
  }
}

}  // namespace duav::detail
