#pragma once
// rheovaned's side of the dead-man (docs/SAFETY.md, "The dead-man"): on a hardware rig it
// switches the outputs off before anything else, then starts rheovane-guard in its own session,
// holding the other end of a socket pair. The guard acts when that end closes without the
// daemon's goodbye, i.e. when the daemon died; the daemon watches the guard and starts a new one
// if it ends. The emulated rigs need no guard: their virtual instruments die with the daemon.
#include <sys/types.h>

#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <thread>

namespace rheovane::daemon {

// [deadman] in the config file.
struct DeadmanOptions {
  bool enabled = true;          // false: no guard (logged as a warning at every start)
  std::filesystem::path guard;  // the guard executable; empty: rheovane-guard next to rheovaned
  double give_up_s = 30.0;      // the guard keeps trying an instrument that does not answer this long
  double ready_timeout_s = 5.0; // the guard must say it is ready within this
};
// Throws std::invalid_argument naming the file and the key.
DeadmanOptions load_deadman_options(const std::filesystem::path& config_path);

// Where the guard appends its line when it acted (read by the run recovery).
std::filesystem::path deadman_report_path(const std::filesystem::path& runs_dir);

class DeadmanGuard {
 public:
  // Starts the guard; throws std::runtime_error saying why when it cannot start or is not ready in time.
  DeadmanGuard(DeadmanOptions options, std::filesystem::path config, std::filesystem::path report);
  // Without release() first, closing the socket makes the guard act, as if the daemon had died:
  // the right thing when the daemon ends on an error.
  ~DeadmanGuard();
  DeadmanGuard(const DeadmanGuard&) = delete;
  DeadmanGuard& operator=(const DeadmanGuard&) = delete;

  // The clean end: the daemon has made the rig safe itself; the guard ends without acting.
  void release();
  [[nodiscard]] pid_t pid() const;
  [[nodiscard]] int restarts() const { return restarts_.load(); }

 private:
  void spawn();         // under mutex_
  void monitor_main();  // restarts a guard that ended while the daemon runs
  void stop_monitor();

  DeadmanOptions options_;
  std::filesystem::path config_, report_, exe_;
  mutable std::mutex mutex_;
  int socket_ = -1;  // our end; the guard holds the other as its fd 3
  pid_t pid_ = -1;
  int wake_ = -1;    // eventfd: stops the monitor
  std::atomic<int> restarts_{0};
  std::thread monitor_;
};

// rheovaned's first act on a hardware rig (a config with [rig]): both outputs off, confirmed by
// readback (throws std::runtime_error when they cannot be confirmed, so the daemon does not start
// on a rig it cannot make safe), then the guard. nullptr without [rig] or with [deadman] enabled = false.
std::unique_ptr<DeadmanGuard> secure_hardware_rig(const std::filesystem::path& config_path,
                                                  const std::filesystem::path& runs_dir);

}  // namespace rheovane::daemon
