// rheovane-guard: the dead-man of rheovaned. Started by the daemon on a hardware rig, in its own
// session, it waits on the daemon's end of a socket pair. When that end closes without the
// daemon's goodbye (the daemon died or was killed), it connects to the shaker's generator and the
// motor supply with the drivers, switches both outputs off, confirms by readback, appends one JSON
// line to the report file (read back by the daemon's run recovery), logs it and exits.
// `rheovane-guard --config FILE --off-now` does the same at once (systemd's ExecStopPost).
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <fcntl.h>
#include <poll.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <ctime>
#include <iostream>

#include <nlohmann/json.hpp>

#include "rheovane/guard/outputs.hpp"
#include "rheovane/guard/protocol.hpp"

namespace {

using namespace rheovane;
using SteadyClock = std::chrono::steady_clock;

struct Args {
  std::string config, report;
  long daemon_pid = 0;
  double give_up_s = 30.0;  // keep trying an instrument that does not answer this long
  double grace_s = 2.0;     // after a signal: how long the daemon's goodbye may still take
  bool off_now = false;
};

enum class Ending { goodbye, daemon_died, signalled, requested };

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// SIGTERM/SIGINT/SIGHUP come through a descriptor, so the wait below sees them with the socket.
int block_signals_into_fd() {
  sigset_t set;
  sigemptyset(&set);
  for (int s : {SIGTERM, SIGINT, SIGHUP}) sigaddset(&set, s);
  sigprocmask(SIG_BLOCK, &set, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  return signalfd(-1, &set, SFD_CLOEXEC);
}

// Reads what the daemon sent; returns the ending once there is one, nullopt while it is alive.
std::optional<Ending> read_daemon(int fd, std::string& pending) {
  char buf[256];
  const ssize_t n = ::read(fd, buf, sizeof buf);
  if (n < 0 && (errno == EINTR || errno == EAGAIN)) return std::nullopt;
  if (n <= 0) return Ending::daemon_died;
  pending.append(buf, static_cast<std::size_t>(n));
  if (pending.find(std::string(guard::goodbye_word) + "\n") != std::string::npos) return Ending::goodbye;
  if (pending.size() > 4096) pending.erase(0, pending.size() - 64);  // nothing else is expected
  return std::nullopt;
}

// Waits for the daemon's goodbye or its end. A signal asks the guard to go: the daemon is then
// given `grace_s` to say goodbye (systemd stops both at once), and without it the guard acts.
Ending wait_for_daemon(int fd, int sigfd, double grace_s) {
  std::string pending;
  std::optional<SteadyClock::time_point> deadline;
  for (;;) {
    pollfd p[2] = {{fd, POLLIN, 0}, {sigfd, POLLIN, 0}};
    int timeout = -1;
    if (deadline) {
      timeout = static_cast<int>(std::max<long>(
          0, std::chrono::duration_cast<std::chrono::milliseconds>(*deadline - SteadyClock::now()).count()));
    }
    const int r = ::poll(p, deadline ? 1 : 2, timeout);
    if (r < 0 && errno == EINTR) continue;
    if (r == 0) return Ending::signalled;
    if (p[0].revents != 0) {
      if (auto e = read_daemon(fd, pending)) return *e;
    }
    if (!deadline && p[1].revents != 0) {
      signalfd_siginfo info{};
      (void)!::read(sigfd, &info, sizeof info);
      spdlog::warn("signal {} received: waiting {} s for rheovaned's goodbye before switching the outputs off",
                   info.ssi_signo, grace_s);
      deadline = SteadyClock::now() + std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(grace_s));
    }
  }
}

void append_report(const std::string& path, const nlohmann::json& line) {
  if (path.empty()) return;
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    spdlog::error("cannot write the report {}: {}", path, std::strerror(errno));
    return;
  }
  const std::string text = line.dump() + "\n";
  if (::write(fd, text.data(), text.size()) != static_cast<ssize_t>(text.size()))
    spdlog::error("report {}: short write: {}", path, std::strerror(errno));
  ::fsync(fd);
  ::close(fd);
}

nlohmann::json output_json(const guard::OutputReport& r) {
  return {{"instrument", r.instrument}, {"endpoint", r.endpoint}, {"off", r.off}, {"attempts", r.attempts},
          {"detail", r.detail}};
}

// Switches both outputs off and reports; the exit status says whether both were confirmed.
int act(const Args& args, const drivers::HardwareRigConfig& rig, Ending why, SteadyClock::time_point noticed,
        const std::string& noticed_at) {
  std::string cause = fmt::format("rheovaned (pid {}) ended without closing", args.daemon_pid);
  if (why == Ending::signalled)
    cause = fmt::format("the guard was told to stop while rheovaned (pid {}) had not closed", args.daemon_pid);
  if (why == Ending::requested) cause = "outputs off on request (--off-now)";
  spdlog::warn("{}: switching the shaker and the motor supply off", cause);
  const guard::OffReport report =
      guard::switch_outputs_off(rig, std::chrono::milliseconds(static_cast<long>(args.give_up_s * 1000)));
  const double reaction_s = std::chrono::duration<double>(SteadyClock::now() - noticed).count();
  const std::string summary = fmt::format("{} at {}; the dead-man guard switched the outputs off {:.3f} s later: {}",
                                          cause, noticed_at, reaction_s, report.summary());
  append_report(args.report, {{"at", noticed_at},
                              {"event", why == Ending::requested ? guard::off_now_event : guard::died_event},
                              {"daemon_pid", args.daemon_pid},
                              {"all_off", report.all_off()},
                              {"reaction_s", reaction_s},
                              {"shaker", output_json(report.shaker)},
                              {"supply", output_json(report.supply)},
                              {"summary", summary}});
  if (report.all_off()) {
    spdlog::warn("{}", summary);
    return 0;
  }
  spdlog::critical("{}", summary);
  return 3;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rheovane-guard: switches the shaker and the motor supply off when rheovaned dies"};
  app.set_version_flag("--version", "rheovane-guard " RHEOVANE_VERSION);
  Args args;
  app.add_option("--config", args.config, "rheovaned's config file; its [rig.shaker] and [rig.supply] are used")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--report", args.report, "append one JSON line here when the guard acted");
  app.add_option("--daemon-pid", args.daemon_pid, "rheovaned's pid, for the log");
  app.add_option("--give-up-s", args.give_up_s, "keep trying an instrument that does not answer this long")
      ->check(CLI::Range(0.5, 3600.0));
  app.add_option("--grace-s", args.grace_s, "after SIGTERM, wait this long for rheovaned's goodbye")
      ->check(CLI::Range(0.0, 60.0));
  app.add_flag("--off-now", args.off_now, "switch the outputs off now and exit (no daemon to watch)");
  CLI11_PARSE(app, argc, argv);

  spdlog::set_default_logger(spdlog::stderr_logger_mt("rheovane-guard"));  // stdout carries the ready word
  std::optional<drivers::HardwareRigConfig> rig;
  try {
    rig = guard::load_outputs_config(args.config);
  } catch (const std::exception& e) {
    std::cerr << "rheovane-guard: " << e.what() << "\n";
    return 2;
  }
  if (!rig) {
    std::cerr << "rheovane-guard: " << args.config << " has no [rig] section: there are no outputs to guard\n";
    return 2;
  }
  if (args.off_now) return act(args, *rig, Ending::requested, SteadyClock::now(), utc_now());

  const int sigfd = block_signals_into_fd();
  if (sigfd < 0 || ::fcntl(guard::daemon_fd, F_GETFD) < 0) {
    std::cerr << "rheovane-guard: no daemon socket on fd " << guard::daemon_fd
              << " (rheovaned starts the guard itself; use --off-now by hand)\n";
    return 2;
  }
  std::cout << guard::ready_word << " " << ::getpid() << std::endl;
  // Nothing more goes to stdout: the daemon's end of that pipe may be gone by the time the guard acts.
  if (const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC); null >= 0) ::dup2(null, STDOUT_FILENO);
  spdlog::info("guarding {} and {} for rheovaned (pid {})", rig->shaker_address, rig->supply_address, args.daemon_pid);

  const Ending why = wait_for_daemon(guard::daemon_fd, sigfd, args.grace_s);
  const auto noticed = SteadyClock::now();
  if (why == Ending::goodbye) {
    spdlog::info("rheovaned closed cleanly; the guard ends");
    return 0;
  }
  return act(args, *rig, why, noticed, utc_now());
}
