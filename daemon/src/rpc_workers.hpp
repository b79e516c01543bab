#pragma once
// Where JSON-RPC handlers run: not on an I/O thread (a handler may wait on an instrument, the
// disk or a 10 000-call batch, and the I/O threads must keep accepting, reading and writing),
// except the reads that copy a few fields from memory (lane io_thread: run by submit() itself,
// on the caller's thread). Three lanes, each with threads of its own, so that no queue of one
// lane can delay another:
// - normal: a bounded pool at a lower CPU priority (nice 10) takes everything else, batches too;
// - quick: one thread at the daemon's priority takes small single reads that answer from memory
//   (rig.status, sweep.status, live.status), so a flood of batches cannot make them wait for a
//   CPU behind the batch workers;
// - priority: one thread takes only the safety requests (sweep.abort, sweep.pause, rig.reset).
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace rheovane::daemon {

enum class Lane { normal, quick, priority, io_thread };

class WorkerPool {
 public:
  using Job = std::function<void()>;
  // workers >= 1 threads for the normal lane, one each for the quick and the priority lane; at
  // most queue_limit normal jobs and as many quick ones wait (the priority lane is bounded by the
  // connections instead: a connection has at most one request in flight).
  WorkerPool(int workers, std::size_t queue_limit);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // False (the job is not run) when the lane's queue is full or the pool is stopping. A job of
  // lane io_thread runs at once, on the calling thread.
  bool submit(Lane lane, Job job);
  // Discards waiting jobs, lets running ones finish, joins. Idempotent.
  void stop();
  [[nodiscard]] std::size_t queued() const;
  // True when called from one of the pool's threads (a handler).
  [[nodiscard]] bool is_worker_thread() const;

 private:
  struct Queue {
    std::deque<Job> jobs;
    std::condition_variable ready;
  };
  void run(Queue& queue);
  bool run_here(const Job& job);
  Queue& queue_of(Lane lane) { return lane == Lane::priority ? priority_ : lane == Lane::quick ? quick_ : normal_; }  // not io_thread

  const std::size_t queue_limit_;
  mutable std::mutex mutex_;
  Queue normal_;
  Queue quick_;
  Queue priority_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

// Called by each I/O thread of the RPC server as it starts (nice -10 where the daemon may).
void raise_this_io_threads_priority();

}  // namespace rheovane::daemon
