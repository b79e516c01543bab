#include "rheovane/daemon/deadman.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <set>
#include <stdexcept>
#include <vector>

#include <toml++/toml.h>

#include "rheovane/guard/outputs.hpp"
#include "rheovane/guard/protocol.hpp"

extern char** environ;

namespace rheovane::daemon {
namespace {

using SteadyClock = std::chrono::steady_clock;
constexpr auto start_give_up = std::chrono::milliseconds(5000);  // safe-off at start: instruments answer or we stop
constexpr auto restart_pause = std::chrono::milliseconds(1000);  // between restarts of a guard that keeps ending

std::string errno_text() { return std::strerror(errno); }

std::filesystem::path find_guard(const DeadmanOptions& o) {
  if (!o.guard.empty()) {
    if (::access(o.guard.c_str(), X_OK) != 0)
      throw std::runtime_error(fmt::format("[deadman] guard = \"{}\" is not an executable file", o.guard.string()));
    return o.guard;
  }
  std::error_code ec;
  const auto here = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path();
  const std::vector<std::filesystem::path> candidates{here / "rheovane-guard", here.parent_path() / "guard" / "rheovane-guard"};
  for (const auto& c : candidates)
    if (::access(c.c_str(), X_OK) == 0) return c;
  throw std::runtime_error(fmt::format(
      "cannot find rheovane-guard (looked for {} and {}): install it next to rheovaned or set [deadman] guard = PATH",
      candidates[0].string(), candidates[1].string()));
}

// Reads the guard's "ready PID" line from its stdout within the deadline.
bool wait_ready(int fd, std::chrono::milliseconds timeout, std::string& said) {
  const auto deadline = SteadyClock::now() + timeout;
  for (;;) {
    if (said.find('\n') != std::string::npos) return said.rfind(guard::ready_word, 0) == 0;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - SteadyClock::now()).count();
    if (left <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    char buf[128];
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) return false;
    said.append(buf, static_cast<std::size_t>(n));
  }
}

// posix_spawn with the guard's descriptors and its own session: a Ctrl-C meant for the daemon's
// terminal, or a signal to the daemon's process group, does not reach it.
pid_t spawn_process(const std::vector<std::string>& argv, int guard_end, int stdout_end) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, guard_end, guard::daemon_fd);
  posix_spawn_file_actions_adddup2(&fa, stdout_end, STDOUT_FILENO);
  // Nothing else of the daemon's (a restarted guard would otherwise inherit the server's listening
  // socket and the instruments' connections, which asio opens without close-on-exec).
  posix_spawn_file_actions_addclosefrom_np(&fa, guard::daemon_fd + 1);
  posix_spawnattr_t at;
  posix_spawnattr_init(&at);
  posix_spawnattr_setflags(&at, POSIX_SPAWN_SETSID | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  sigset_t none, defaults;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&at, &none);  // rheovaned blocks SIGINT/SIGTERM for its sigwait
  sigemptyset(&defaults);
  for (int s : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) sigaddset(&defaults, s);
  posix_spawnattr_setsigdefault(&at, &defaults);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, args[0], &fa, &at, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&at);
  if (rc != 0) throw std::runtime_error(fmt::format("cannot start {}: {}", argv[0], std::strerror(rc)));
  return pid;
}

std::string exit_text(int status) {
  if (WIFEXITED(status)) return fmt::format("exit status {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return fmt::format("signal {}", WTERMSIG(status));
  return "unknown status";
}

// Reaps the guard, waiting up to `timeout` for it to end.
std::optional<int> reap(pid_t pid, std::chrono::milliseconds timeout) {
  const auto deadline = SteadyClock::now() + timeout;
  for (;;) {
    int status = 0;
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return status;
    if (r < 0 || SteadyClock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace

DeadmanOptions load_deadman_options(const std::filesystem::path& config_path) {
  DeadmanOptions o;
  toml::table table;
  try {
    table = toml::parse_file(config_path.string());
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(config_path.string() + ": not valid TOML: " + std::string(e.description()));
  }
  const toml::table* t = table["deadman"].as_table();
  if (!t) return o;
  const std::string where = config_path.string() + " [deadman].";
  const std::set<std::string> known{"enabled", "guard", "give_up_s"};
  for (auto&& [key, value] : *t)
    if (!known.count(std::string(key.str())))
      throw std::invalid_argument(where + std::string(key.str()) + ": unknown key (known: enabled, guard, give_up_s)");
  if (auto n = (*t)["enabled"]; n) {
    if (!n.is_boolean()) throw std::invalid_argument(where + "enabled: must be true or false");
    o.enabled = *n.value<bool>();
  }
  if (auto n = (*t)["guard"]; n) {
    if (!n.is_string()) throw std::invalid_argument(where + "guard: must be the path of rheovane-guard");
    o.guard = *n.value<std::string>();
  }
  if (auto n = (*t)["give_up_s"]; n) {
    const auto v = n.value<double>();
    if (!v || *v < 1.0 || *v > 3600.0) throw std::invalid_argument(where + "give_up_s: must be a number in 1..3600 (seconds)");
    o.give_up_s = *v;
  }
  return o;
}

std::filesystem::path deadman_report_path(const std::filesystem::path& runs_dir) { return runs_dir / "deadman.jsonl"; }

DeadmanGuard::DeadmanGuard(DeadmanOptions options, std::filesystem::path config, std::filesystem::path report)
    : options_(std::move(options)),
      config_(std::filesystem::absolute(config)),
      report_(std::filesystem::absolute(report)),
      exe_(find_guard(options_)) {
  wake_ = ::eventfd(0, EFD_CLOEXEC);
  if (wake_ < 0) throw std::runtime_error("dead-man: eventfd: " + errno_text());
  {
    std::lock_guard lock(mutex_);
    spawn();
  }
  monitor_ = std::thread([this] { monitor_main(); });
}

DeadmanGuard::~DeadmanGuard() {
  stop_monitor();
  std::lock_guard lock(mutex_);
  if (socket_ >= 0) ::close(socket_);  // no goodbye said: the guard acts
  socket_ = -1;
  if (pid_ > 0) {
    // The guard's report is what matters; reap it if it ends soon, else init will.
    (void)reap(pid_, std::chrono::milliseconds(100));
  }
  if (wake_ >= 0) ::close(wake_);
}

void DeadmanGuard::spawn() {
  int sv[2], out[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
    throw std::runtime_error("dead-man: socketpair: " + errno_text());
  if (::pipe2(out, O_CLOEXEC) != 0) {
    ::close(sv[0]);
    ::close(sv[1]);
    throw std::runtime_error("dead-man: pipe: " + errno_text());
  }
  const std::vector<std::string> argv{exe_.string(), "--config", config_.string(), "--report", report_.string(),
                                      "--daemon-pid", std::to_string(::getpid()), "--give-up-s",
                                      fmt::format("{}", options_.give_up_s)};
  pid_t pid = -1;
  try {
    pid = spawn_process(argv, sv[1], out[1]);
  } catch (...) {
    for (int fd : {sv[0], sv[1], out[0], out[1]}) ::close(fd);
    throw;
  }
  ::close(sv[1]);
  ::close(out[1]);
  std::string said;
  const bool ready = wait_ready(out[0], std::chrono::milliseconds(static_cast<long>(options_.ready_timeout_s * 1000)), said);
  ::close(out[0]);
  if (!ready) {
    ::close(sv[0]);
    ::kill(pid, SIGKILL);
    const auto status = reap(pid, std::chrono::milliseconds(1000));
    throw std::runtime_error(fmt::format("the dead-man guard {} did not start ({}; its messages are above)", exe_.string(),
                                         status ? exit_text(*status) : "no ready word within " +
                                                                           fmt::format("{} s", options_.ready_timeout_s)));
  }
  socket_ = sv[0];
  pid_ = pid;
  spdlog::info("dead-man guard started (pid {}): it switches the shaker and the motor off if rheovaned dies", pid);
}

void DeadmanGuard::monitor_main() {
  for (;;) {
    int fd = -1;
    {
      std::lock_guard lock(mutex_);
      fd = socket_;
    }
    pollfd p[2] = {{wake_, POLLIN, 0}, {fd, POLLIN, 0}};
    const int r = ::poll(p, fd >= 0 ? 2 : 1, fd >= 0 ? -1 : static_cast<int>(restart_pause.count()));
    if (r < 0 && errno == EINTR) continue;
    if (p[0].revents != 0) return;
    std::lock_guard lock(mutex_);
    if (fd >= 0 && p[1].revents != 0) {
      // The guard never writes after its ready word: readable means it ended.
      ::close(socket_);
      socket_ = -1;
      const auto status = reap(pid_, std::chrono::milliseconds(1000));
      spdlog::error("the dead-man guard (pid {}) ended ({}) while rheovaned runs: starting a new one", pid_,
                    status ? exit_text(*status) : "not reaped");
      pid_ = -1;
      std::this_thread::sleep_for(restart_pause);
    }
    if (socket_ < 0) {
      try {
        spawn();
        ++restarts_;
      } catch (const std::exception& e) {
        spdlog::error("dead-man guard: {}; the rig is unguarded until it starts (trying again)", e.what());
      }
    }
  }
}

void DeadmanGuard::stop_monitor() {
  if (!monitor_.joinable()) return;
  const std::uint64_t one = 1;
  (void)!::write(wake_, &one, sizeof one);
  monitor_.join();
}

void DeadmanGuard::release() {
  stop_monitor();
  std::lock_guard lock(mutex_);
  if (socket_ < 0) return;
  const std::string word = std::string(guard::goodbye_word) + "\n";
  if (::send(socket_, word.data(), word.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(word.size()))
    spdlog::warn("dead-man guard: could not say goodbye ({}); it will switch the outputs off again", errno_text());
  ::close(socket_);
  socket_ = -1;
  if (const auto status = reap(pid_, std::chrono::milliseconds(2000)))
    spdlog::info("dead-man guard (pid {}) ended: {}", pid_, exit_text(*status));
  pid_ = -1;
}

pid_t DeadmanGuard::pid() const {
  std::lock_guard lock(mutex_);
  return pid_;
}

std::unique_ptr<DeadmanGuard> secure_hardware_rig(const std::filesystem::path& config_path,
                                                  const std::filesystem::path& runs_dir) {
  const auto outputs = guard::load_outputs_config(config_path);
  if (!outputs) return nullptr;
  const guard::OffReport off = guard::switch_outputs_off(*outputs, start_give_up);
  if (!off.all_off()) throw std::runtime_error("at start, could not make the rig safe: " + off.summary());
  spdlog::info("at start: {}", off.summary());
  const DeadmanOptions options = load_deadman_options(config_path);
  if (!options.enabled) {
    spdlog::warn("[deadman] enabled = false: if rheovaned dies, nothing will switch the shaker and the motor off");
    return nullptr;
  }
  std::filesystem::create_directories(runs_dir);
  return std::make_unique<DeadmanGuard>(options, config_path, deadman_report_path(runs_dir));
}

}  // namespace rheovane::daemon
