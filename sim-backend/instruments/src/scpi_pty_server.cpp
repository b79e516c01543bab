#include "rheovane/sim/instruments/scpi_pty_server.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <stdexcept>
#include <termios.h>
#include <unistd.h>

#include "rheovane/protocols/scpi.hpp"

namespace rheovane::sim::instruments {

ScpiPtyServer::ScpiPtyServer(ScpiDevice& device) : device_(device) {
  master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0)
    throw std::runtime_error(std::string("SCPI pty server: cannot create a pseudo-terminal: ") + std::strerror(errno));
  char name[128] = {};
  if (::ptsname_r(master_, name, sizeof name) != 0) throw std::runtime_error("SCPI pty server: ptsname failed");
  slave_path_ = name;
  // Raw mode on the slave before anyone writes: no echo of replies back into our input.
  slave_keepalive_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (slave_keepalive_ >= 0) {
    termios t{};
    ::tcgetattr(slave_keepalive_, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(slave_keepalive_, TCSANOW, &t);
  }
  ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
}

ScpiPtyServer::~ScpiPtyServer() {
  stop();
  if (slave_keepalive_ >= 0) ::close(slave_keepalive_);
  if (master_ >= 0) ::close(master_);
}

void ScpiPtyServer::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { run(); });
}

void ScpiPtyServer::stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

void ScpiPtyServer::run() {
  protocols::scpi::LineAssembler lines(64 * 1024);
  char buf[512];
  while (running_) {
    pollfd p{master_, POLLIN, 0};
    if (::poll(&p, 1, 20) <= 0) continue;
    ssize_t r = ::read(master_, buf, sizeof buf);
    if (r <= 0) continue;
    lines.feed({buf, static_cast<std::size_t>(r)});
    while (auto line = lines.next_line()) {
      auto reply = device_.handle_line(*line);
      if (!reply) continue;
      std::string out = *reply + "\n";
      std::size_t done = 0;
      for (int guard = 0; done < out.size() && guard < 1000; ++guard) {
        ssize_t w = ::write(master_, out.data() + done, out.size() - done);
        if (w > 0) done += static_cast<std::size_t>(w);
        else ::poll(nullptr, 0, 1);
      }
    }
  }
}

}  // namespace rheovane::sim::instruments
