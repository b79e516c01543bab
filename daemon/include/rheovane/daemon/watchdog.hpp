#pragma once
// systemd's notify protocol for rheovaned (Type=notify, WatchdogSec=; packaging/systemd/): READY=1
// once it serves, STOPPING=1 when it shuts down, and WATCHDOG=1 only while every registered
// progress probe answers. A probe is a small call into one of the daemon's loops (the sweep
// engine's status, the RPC server answering on its socket): a loop that hangs makes its probe
// block or fail, the pings stop, systemd kills the daemon, and the dead-man guard acts.
// Outside systemd (no NOTIFY_SOCKET) it does nothing.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace rheovane::daemon {

struct ProgressProbe {
  std::string name;                // for the log: "sweep engine", "rpc server"
  std::function<bool()> answers;   // true: the loop made progress; may block (then no ping)
};

class SystemdWatchdog {
 public:
  // Reads WATCHDOG_USEC/WATCHDOG_PID (sd_watchdog_enabled); pings every half of that period.
  explicit SystemdWatchdog(std::vector<ProgressProbe> probes);
  ~SystemdWatchdog();  // stop()
  // STOPPING=1 and no more pings (before the loops it probes are taken down).
  void stop();
  SystemdWatchdog(const SystemdWatchdog&) = delete;
  SystemdWatchdog& operator=(const SystemdWatchdog&) = delete;

  // READY=1 (with the status line) and starts the pings when systemd asked for them.
  void ready(const std::string& status);
  [[nodiscard]] bool enabled() const { return interval_.count() > 0; }
  [[nodiscard]] std::chrono::microseconds interval() const { return interval_; }
  [[nodiscard]] std::uint64_t pings() const { return pings_.load(); }

 private:
  void run();
  bool probes_answer();

  std::vector<ProgressProbe> probes_;
  std::chrono::microseconds interval_{0};
  std::atomic<std::uint64_t> pings_{0};
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

// A probe of an HTTP server: connects to address:port and counts any HTTP status line within
// `timeout` as an answer (an authentication refusal is an answer too: the loop is alive).
bool http_server_answers(const std::string& address, unsigned port, std::chrono::milliseconds timeout);

// Whether this build can talk to systemd (libsystemd was found).
bool systemd_support_built();

}  // namespace rheovane::daemon
