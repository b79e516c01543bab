// systemd's watchdog as rheovaned feeds it: READY=1, then WATCHDOG=1 only while every progress
// probe answers; a probe that blocks (a hung loop) or fails holds the pings back, so systemd
// kills the daemon and the dead-man guard acts. Here the notify socket is the test's own.
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <thread>

#include "rheovane/daemon/watchdog.hpp"

using namespace rheovane::daemon;
using namespace std::chrono_literals;

namespace {

class NotifySocket {
 public:
  NotifySocket() {
    path_ = "/tmp/rheovane-notify-" + std::to_string(::getpid());
    ::unlink(path_.c_str());
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path_.c_str());
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    ::setenv("NOTIFY_SOCKET", path_.c_str(), 1);
    ::setenv("WATCHDOG_USEC", "200000", 1);  // systemd's WatchdogSec=0.2: pings every 100 ms
    ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
  }
  ~NotifySocket() {
    ::close(fd_);
    ::unlink(path_.c_str());
    for (const char* v : {"NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID"}) ::unsetenv(v);
  }
  // The messages that arrive within `window`.
  std::vector<std::string> receive_for(std::chrono::milliseconds window) {
    std::vector<std::string> got;
    const auto end = std::chrono::steady_clock::now() + window;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
      pollfd p{fd_, POLLIN, 0};
      if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) <= 0) return got;
      char buf[512];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n > 0) got.emplace_back(buf, static_cast<std::size_t>(n));
    }
  }
  // Waits up to `timeout` for a message that starts with `prefix`.
  bool wait_for(const std::string& prefix, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      for (const auto& m : receive_for(50ms))
        if (m.rfind(prefix, 0) == 0) return true;
    }
    return false;
  }
  static int count(const std::vector<std::string>& v, const std::string& prefix) {
    int n = 0;
    for (const auto& m : v) n += m.rfind(prefix, 0) == 0;
    return n;
  }

 private:
  std::string path_;
  int fd_ = -1;
};

// A probe the test can hang (blocks until released) or make fail.
struct ControlledProbe {
  std::mutex m;
  std::condition_variable cv;
  bool hung = false;
  std::atomic<bool> fails{false};
  bool answer() {
    std::unique_lock lock(m);
    cv.wait(lock, [this] { return !hung; });
    return !fails;
  }
  void hang(bool h) {
    {
      std::lock_guard lock(m);
      hung = h;
    }
    cv.notify_all();
  }
};

TEST(SystemdWatchdog, PingsOnlyWhileEveryProbeAnswers) {
  if (!systemd_support_built()) GTEST_SKIP() << "built without libsystemd";
  NotifySocket notify;
  ControlledProbe probe;
  {
    SystemdWatchdog w({{"always", [] { return true; }}, {"controlled", [&probe] { return probe.answer(); }}});
    ASSERT_TRUE(w.enabled());
    EXPECT_EQ(w.interval(), 100ms);
    w.ready("test");
    EXPECT_TRUE(notify.wait_for("READY=1", 2s));
    EXPECT_TRUE(notify.wait_for("WATCHDOG=1", 2s));

    probe.hang(true);  // the loop behind the probe hangs
    (void)notify.receive_for(150ms);  // a ping already on its way
    EXPECT_EQ(NotifySocket::count(notify.receive_for(600ms), "WATCHDOG=1"), 0);
    probe.hang(false);
    EXPECT_TRUE(notify.wait_for("WATCHDOG=1", 2s));

    probe.fails = true;  // the probe answers that its loop made no progress
    (void)notify.receive_for(150ms);
    EXPECT_EQ(NotifySocket::count(notify.receive_for(600ms), "WATCHDOG=1"), 0);
    probe.fails = false;
    EXPECT_TRUE(notify.wait_for("WATCHDOG=1", 2s));
  }
  EXPECT_TRUE(notify.wait_for("STOPPING=1", 1s));
}

TEST(SystemdWatchdog, OutsideSystemdItStaysQuiet) {
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  SystemdWatchdog w({{"never asked", [] { return true; }}});
  EXPECT_FALSE(w.enabled());
  w.ready("test");
  EXPECT_EQ(w.pings(), 0u);
}

TEST(HttpProbe, AnyHttpAnswerCountsAndSilenceDoesNot) {
  const int listener = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::listen(listener, 4), 0);
  socklen_t len = sizeof a;
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&a), &len);
  const unsigned port = ntohs(a.sin_port);
  std::atomic<bool> answer{true};
  std::thread server([&] {
    for (int i = 0; i < 2; ++i) {
      const int c = ::accept(listener, nullptr, nullptr);
      if (c < 0) return;
      char buf[256];
      (void)::recv(c, buf, sizeof buf, 0);
      if (answer) {
        const char reply[] = "HTTP/1.1 401 Unauthorized\r\nContent-Length: 0\r\n\r\n";
        (void)::send(c, reply, sizeof reply - 1, MSG_NOSIGNAL);
      } else {
        std::this_thread::sleep_for(600ms);  // a hung server: accepts, never answers
      }
      ::close(c);
    }
  });
  EXPECT_TRUE(http_server_answers("127.0.0.1", port, 2s));
  answer = false;
  EXPECT_FALSE(http_server_answers("127.0.0.1", port, 300ms));
  server.join();
  ::close(listener);
  EXPECT_FALSE(http_server_answers("127.0.0.1", port, 300ms));  // nobody listens
}

}  // namespace
