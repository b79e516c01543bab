#include "rheovane/sim/instruments/scpi_tcp_server.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <cstring>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdexcept>
#include <sys/socket.h>
#include <unistd.h>

#include "rheovane/protocols/scpi.hpp"

namespace rheovane::sim::instruments {

ScpiTcpServer::ScpiTcpServer(ScpiDevice& device, std::uint16_t port) : device_(device) {
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw std::runtime_error(std::string("SCPI server: socket: ") + std::strerror(errno));
  int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);  // loopback only, never a lab network
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_fd_, 8) != 0) {
    std::string why = std::strerror(errno);
    ::close(listen_fd_);
    throw std::runtime_error("SCPI server: cannot listen on 127.0.0.1:" + std::to_string(port) + ": " + why);
  }
  socklen_t len = sizeof a;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
}

ScpiTcpServer::~ScpiTcpServer() {
  stop();
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

void ScpiTcpServer::start() {
  if (running_.exchange(true)) return;
  acceptor_ = std::thread([this] { accept_loop(); });
}

void ScpiTcpServer::stop() {
  if (!running_.exchange(false)) return;
  if (acceptor_.joinable()) acceptor_.join();
  std::list<Session> sessions;
  {
    std::lock_guard lock(mutex_);
    sessions.swap(sessions_);
  }
  for (auto& s : sessions) s.thread.join();
}

void ScpiTcpServer::set_faults(const LinkFaults& f) {
  std::lock_guard lock(mutex_);
  faults_ = f;
  disconnect_done_ = false;
  fault_base_ = commands_;
  rng_.seed(f.seed);
  device_.inject_error(f.error_on, f.error_code, f.error_message);
}

LinkFaults ScpiTcpServer::faults() const {
  std::lock_guard lock(mutex_);
  return faults_;
}

void ScpiTcpServer::drop_connections() { ++generation_; }

void ScpiTcpServer::accept_loop() {
  while (running_) {
    pollfd p{listen_fd_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) continue;
    if (faults().refuse_connections) {
      ::close(fd);
      continue;
    }
    int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    ++accepted_;
    std::lock_guard lock(mutex_);
    // Reap sessions that ended (a client that reconnects for days must not pile up threads).
    for (auto it = sessions_.begin(); it != sessions_.end();) {
      if (it->done->load()) {
        it->thread.join();
        it = sessions_.erase(it);
      } else {
        ++it;
      }
    }
    auto done = std::make_shared<std::atomic<bool>>(false);
    sessions_.push_back({std::thread([this, fd, done] {
                           serve(fd);
                           done->store(true);
                         }),
                         done});
  }
}

bool ScpiTcpServer::send_reply(int fd, std::string reply) {
  LinkFaults f = faults();
  bool drop = false, garble = false;
  {
    std::lock_guard lock(mutex_);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    drop = f.drop_probability > 0 && u(rng_) < f.drop_probability;
    garble = f.garble_probability > 0 && u(rng_) < f.garble_probability;
  }
  if (drop) return true;
  if (garble && !reply.empty()) reply[reply.size() / 2] = static_cast<char>(reply[reply.size() / 2] ^ 0x5A);
  if (f.reply_delay.count() > 0) std::this_thread::sleep_for(f.reply_delay);
  reply += '\n';
  std::size_t done = 0;
  while (done < reply.size()) {
    ssize_t w = ::send(fd, reply.data() + done, reply.size() - done, MSG_NOSIGNAL);
    if (w <= 0) return false;
    done += static_cast<std::size_t>(w);
  }
  return true;
}

void ScpiTcpServer::serve(int fd) {
  int generation = generation_;
  protocols::scpi::LineAssembler lines(64 * 1024);
  char buf[1024];
  while (running_ && generation == generation_) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    ssize_t r = ::recv(fd, buf, sizeof buf, 0);
    if (r <= 0) break;
    lines.feed({buf, static_cast<std::size_t>(r)});
    bool close_now = false;
    while (auto line = lines.next_line()) {
      int n = ++commands_;
      auto reply = device_.handle_line(*line);
      if (reply && !send_reply(fd, *reply)) {
        close_now = true;
        break;
      }
      std::lock_guard lock(mutex_);
      if (faults_.disconnect_after > 0 && !disconnect_done_ && n - fault_base_ >= faults_.disconnect_after) {
        disconnect_done_ = true;
        close_now = true;
        break;
      }
    }
    if (close_now) break;
  }
  ::close(fd);
}

}  // namespace rheovane::sim::instruments
