#include "rheovane/sim/instruments/scpi_pty_server.hpp"


#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <stdexcept>
#include <termios.h>
#include <unistd.h>

#include "rheovane/protocols/scpi.hpp"

#include "raw_pty.hpp"

namespace rheovane::sim::instruments {

ScpiPtyServer::ScpiPtyServer(ScpiDevice& device) : device_(device) {
  RawPty pty = open_raw_pty("SCPI pty server");
  master_ = pty.master;
  slave_keepalive_ = pty.slave_keepalive;
  slave_path_ = pty.slave_path;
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
