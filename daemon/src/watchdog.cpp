#include "rheovane/daemon/watchdog.hpp"

#include <spdlog/spdlog.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#ifdef RHEOVANE_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace rheovane::daemon {
namespace {

void notify(const std::string& state) {
#ifdef RHEOVANE_HAVE_SYSTEMD
  (void)sd_notify(0, state.c_str());
#else
  (void)state;
#endif
}

std::chrono::microseconds watchdog_period() {
#ifdef RHEOVANE_HAVE_SYSTEMD
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) return std::chrono::microseconds(usec);
#endif
  return std::chrono::microseconds(0);
}

bool wait_fd(int fd, short events, std::chrono::steady_clock::time_point deadline) {
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left.count()));
    if (r < 0 && errno == EINTR) continue;
    return r > 0;
  }
}

}  // namespace

bool systemd_support_built() {
#ifdef RHEOVANE_HAVE_SYSTEMD
  return true;
#else
  return false;
#endif
}

SystemdWatchdog::SystemdWatchdog(std::vector<ProgressProbe> probes)
    : probes_(std::move(probes)), interval_(watchdog_period() / 2) {}

SystemdWatchdog::~SystemdWatchdog() { stop(); }

void SystemdWatchdog::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stop_) return;
    stop_ = true;
  }
  notify("STOPPING=1");
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void SystemdWatchdog::ready(const std::string& status) {
  notify("READY=1\nSTATUS=" + status);
  if (!enabled()) {
    if (std::getenv("NOTIFY_SOCKET") && !systemd_support_built())
      spdlog::warn("started by systemd, but this build has no libsystemd: the watchdog cannot be fed");
    return;
  }
  spdlog::info("systemd watchdog: pinging every {} ms while {} probes answer", interval_.count() / 1000, probes_.size());
  thread_ = std::thread([this] { run(); });
}

bool SystemdWatchdog::probes_answer() {
  for (const auto& p : probes_) {
    bool ok = false;
    try {
      ok = p.answers();
    } catch (const std::exception& e) {
      spdlog::error("watchdog probe '{}' threw: {}", p.name, e.what());
    }
    if (!ok) {
      spdlog::error("watchdog probe '{}' made no progress: not pinging systemd", p.name);
      return false;
    }
  }
  return true;
}

void SystemdWatchdog::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    lock.unlock();
    const bool alive = probes_answer();  // a probe that blocks holds the pings back: that is the point
    lock.lock();
    if (stop_) break;
    if (alive) {
      notify("WATCHDOG=1");
      ++pings_;
    }
    cv_.wait_for(lock, interval_, [this] { return stop_; });
  }
}

bool http_server_answers(const std::string& address, unsigned port, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return false;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  // A server listening on every interface answers on loopback.
  const std::string host = (address.empty() || address == "0.0.0.0") ? "127.0.0.1" : address;
  bool ok = ::inet_pton(AF_INET, host.c_str(), &a.sin_addr) == 1;
  if (ok && ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
    ok = errno == EINPROGRESS && wait_fd(fd, POLLOUT, deadline);
  if (ok) {
    const std::string request = "GET / HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n";
    ok = ::send(fd, request.data(), request.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(request.size());
  }
  std::string reply;
  while (ok && reply.size() < 12 && wait_fd(fd, POLLIN, deadline)) {
    char buf[64];
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    reply.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return ok && reply.rfind("HTTP/1.", 0) == 0;
}

}  // namespace rheovane::daemon
