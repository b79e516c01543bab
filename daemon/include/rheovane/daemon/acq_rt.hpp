#pragma once
// Real-time hygiene for the acquisition threads, where the system allows it: SCHED_FIFO at a
// priority, mlockall (no page faults on the acquisition path), and CPU affinity. Each measure
// falls back to the ordinary scheduler when refused (unprivileged, RLIMIT_MEMLOCK, a CPU that
// does not exist), and the report says which applied, for one log line at start.
#include <string>
#include <utility>
#include <vector>

namespace rheovane::daemon::acq {

struct RtOptions {
  bool sched_fifo = true;
  int priority = 50;            // as ros2_control's default for its control loop
  bool lock_memory = true;
  std::vector<int> cpus;        // empty: no pinning
};

struct RtReport {
  std::string sched, memory, affinity;
  [[nodiscard]] std::string line() const { return "sched: " + sched + "; memory: " + memory + "; affinity: " + affinity; }
};

// Locks the process's memory once (mlockall MCL_CURRENT | MCL_FUTURE); the text says what happened.
std::string lock_process_memory(bool wanted);
// Applies scheduling and affinity to the calling thread; returns {sched, affinity} texts.
std::pair<std::string, std::string> apply_thread_rt(const RtOptions& o);

}  // namespace rheovane::daemon::acq
