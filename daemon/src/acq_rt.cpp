#include "rheovane/daemon/acq_rt.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <mutex>
#include <thread>

namespace rheovane::daemon::acq {

std::string lock_process_memory(bool wanted) {
  if (!wanted) return "not requested";
  // Once per process: later loops reuse the lock (and a second refusal would say nothing new).
  static std::once_flag once;
  static std::string result;
  std::call_once(once, [] {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      result = "mlockall applied";
    } else {
      result = std::string("mlockall refused (") + std::strerror(errno) +
               "), pages may fault; raise RLIMIT_MEMLOCK or grant CAP_IPC_LOCK";
    }
  });
  return result;
}

std::pair<std::string, std::string> apply_thread_rt(const RtOptions& o) {
  std::string sched = "SCHED_OTHER (not requested)";
  if (o.sched_fifo) {
    sched_param p{};
    p.sched_priority = o.priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    sched = rc == 0 ? "SCHED_FIFO " + std::to_string(o.priority) + " applied"
                    : std::string("SCHED_FIFO refused (") + std::strerror(rc) + "), SCHED_OTHER kept; grant CAP_SYS_NICE";
  }
  std::string affinity = "not pinned (no cpus configured)";
  if (!o.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    std::string list;
    const int n = static_cast<int>(std::thread::hardware_concurrency());
    for (int c : o.cpus) {
      if (c >= 0 && c < n && c < CPU_SETSIZE) {
        CPU_SET(c, &set);
        list += (list.empty() ? "" : ",") + std::to_string(c);
      }
    }
    if (list.empty()) {
      affinity = "not pinned (no configured cpu exists on this machine)";
    } else {
      const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
      affinity = rc == 0 ? "pinned to cpu " + list : std::string("pinning refused (") + std::strerror(rc) + ")";
    }
  }
  return {sched, affinity};
}

}  // namespace rheovane::daemon::acq
