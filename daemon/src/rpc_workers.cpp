// The handler pool of the RPC server: two FIFO queues, each with its own threads.
#include "rpc_workers.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <exception>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace rheovane::daemon {
namespace {

// The ordinary lane runs at a lower scheduling priority than the acquisition, the sweep and the
// supervisor: a client flooding the API (10 000-call batches) must never starve the analysis
// thread until the supervisor sees a sensor as silent and faults the rig (found in the access
// tests). Linux applies nice per thread (setpriority on the thread id).
constexpr int normal_lane_nice = 10;

void lower_this_threads_priority() {
  const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
  if (::setpriority(PRIO_PROCESS, tid, normal_lane_nice) != 0) {
    spdlog::debug("rpc worker: could not lower its priority (setpriority failed); it runs at the daemon's");
  }
}

}  // namespace

WorkerPool::WorkerPool(int workers, std::size_t queue_limit) : queue_limit_(queue_limit) {
  threads_.emplace_back([this] { run(priority_); });
  for (int i = 0; i < std::max(1, workers); ++i) {
    threads_.emplace_back([this] {
      lower_this_threads_priority();
      run(normal_);
    });
  }
}

WorkerPool::~WorkerPool() { stop(); }

bool WorkerPool::submit(Lane lane, Job job) {
  {
    const std::lock_guard lock(mutex_);
    if (stopping_) return false;
    Queue& queue = lane == Lane::priority ? priority_ : normal_;
    if (lane == Lane::normal && queue.jobs.size() >= queue_limit_) return false;
    queue.jobs.push_back(std::move(job));
  }
  (lane == Lane::priority ? priority_ : normal_).ready.notify_one();
  return true;
}

void WorkerPool::run(Queue& queue) {
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mutex_);
      queue.ready.wait(lock, [&] { return stopping_ || !queue.jobs.empty(); });
      if (stopping_) return;
      job = std::move(queue.jobs.front());
      queue.jobs.pop_front();
    }
    try {
      job();
    } catch (const std::exception& e) {
      // The dispatcher answers every handler's exception itself; this is a transport bug.
      spdlog::error("rpc worker: a job threw: {}; the worker carries on", e.what());
    }
  }
}

void WorkerPool::stop() {
  {
    const std::lock_guard lock(mutex_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
    normal_.jobs.clear();
    priority_.jobs.clear();
  }
  normal_.ready.notify_all();
  priority_.ready.notify_all();
  for (auto& t : threads_) {
    if (t.joinable() && t.get_id() != std::this_thread::get_id()) t.join();
  }
  threads_.clear();
}

std::size_t WorkerPool::queued() const {
  const std::lock_guard lock(mutex_);
  return normal_.jobs.size() + priority_.jobs.size();
}

}  // namespace rheovane::daemon

namespace rheovane::daemon {

bool WorkerPool::is_worker_thread() const {
  const std::lock_guard lock(mutex_);
  return std::any_of(threads_.begin(), threads_.end(),
                     [](const std::thread& t) { return t.get_id() == std::this_thread::get_id(); });
}

}  // namespace rheovane::daemon
