// The handler pool of the RPC server: three FIFO queues, each with its own threads.
#include "rpc_workers.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <exception>

#include <pthread.h>
#include <sched.h>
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

// The safety lane (sweep.abort, sweep.pause, rig.reset) runs under SCHED_FIFO at the lowest
// real-time priority where the daemon may (CAP_SYS_NICE, as for the acquisition readers, which
// stay above it at priority 50): an idle lane thread otherwise waits for a CPU like any other
// thread when the machine is loaded, and that wake-up was the abort's remaining tail
// (docs/performance/rpc.md). Its handlers are short and block on the disk, not the CPU; a flood
// of them is bounded by the operator role and the per-connection rate limit.
constexpr int safety_lane_fifo_priority = 1;

void raise_this_threads_priority() {
  sched_param param{};
  param.sched_priority = safety_lane_fifo_priority;
  if (const int rc = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &param); rc != 0) {
    spdlog::debug("rpc worker: the safety lane keeps SCHED_OTHER (SCHED_FIFO refused: {}); grant CAP_SYS_NICE for it",
                  std::strerror(rc));
  }
}

}  // namespace

// The I/O threads read every request and write every reply, the safety lane's too: at the
// default priority they wait for a CPU behind the clients that flood the daemon (on the lab PC,
// processes of the same user), and that wait was most of rig.status's p99 under the 10 000-call
// batches of the load test (docs/performance/rpc.md). A nice of -10 (CAP_SYS_NICE, as for
// the safety lane) lets them preempt those clients without a real-time class: their work per
// wake-up is short (parsing and handlers run on the lanes, except the memory reads).
void raise_this_io_threads_priority() {
  constexpr int io_thread_nice = -10;
  const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
  if (::setpriority(PRIO_PROCESS, tid, io_thread_nice) != 0) {
    spdlog::debug("rpc server: an I/O thread keeps the daemon's priority (nice {} refused: {}); grant CAP_SYS_NICE for it",
                  io_thread_nice, std::strerror(errno));
  }
}

WorkerPool::WorkerPool(int workers, std::size_t queue_limit) : queue_limit_(queue_limit) {
  threads_.emplace_back([this] {
    raise_this_threads_priority();
    run(priority_);
  });
  threads_.emplace_back([this] { run(quick_); });
  for (int i = 0; i < std::max(1, workers); ++i) {
    threads_.emplace_back([this] {
      lower_this_threads_priority();
      run(normal_);
    });
  }
}

WorkerPool::~WorkerPool() { stop(); }

bool WorkerPool::submit(Lane lane, Job job) {
  if (lane == Lane::io_thread) return run_here(job);
  {
    const std::lock_guard lock(mutex_);
    if (stopping_) return false;
    Queue& queue = queue_of(lane);
    if (lane != Lane::priority && queue.jobs.size() >= queue_limit_) return false;
    queue.jobs.push_back(std::move(job));
  }
  queue_of(lane).ready.notify_one();
  return true;
}

bool WorkerPool::run_here(const Job& job) {
  {
    const std::lock_guard lock(mutex_);
    if (stopping_) return false;
  }
  try {
    job();
  } catch (const std::exception& e) {
    spdlog::error("rpc: a job on the I/O thread threw: {}; the thread carries on", e.what());
  }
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
    quick_.jobs.clear();
    priority_.jobs.clear();
  }
  normal_.ready.notify_all();
  quick_.ready.notify_all();
  priority_.ready.notify_all();
  for (auto& t : threads_) {
    if (t.joinable() && t.get_id() != std::this_thread::get_id()) t.join();
  }
  threads_.clear();
}

std::size_t WorkerPool::queued() const {
  const std::lock_guard lock(mutex_);
  return normal_.jobs.size() + quick_.jobs.size() + priority_.jobs.size();
}

}  // namespace rheovane::daemon

namespace rheovane::daemon {

bool WorkerPool::is_worker_thread() const {
  const std::lock_guard lock(mutex_);
  return std::any_of(threads_.begin(), threads_.end(),
                     [](const std::thread& t) { return t.get_id() == std::this_thread::get_id(); });
}

}  // namespace rheovane::daemon
