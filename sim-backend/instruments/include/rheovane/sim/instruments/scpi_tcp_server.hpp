#pragma once
// Raw-socket SCPI server (the LXI "port 5025" service) on 127.0.0.1: '\n'-terminated program
// messages in, response messages out, one thread per connection, with the link faults of
// faults.hpp applied to replies and connections. Serves one ScpiDevice.
#include <atomic>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>

#include "rheovane/sim/instruments/faults.hpp"
#include "rheovane/sim/instruments/scpi_device.hpp"

namespace rheovane::sim::instruments {

class ScpiTcpServer {
 public:
  // port 0: an ephemeral port (see port()). Throws std::runtime_error when it cannot bind.
  ScpiTcpServer(ScpiDevice& device, std::uint16_t port = 0);
  ~ScpiTcpServer();
  ScpiTcpServer(const ScpiTcpServer&) = delete;
  ScpiTcpServer& operator=(const ScpiTcpServer&) = delete;

  void start();
  void stop();
  [[nodiscard]] std::uint16_t port() const { return port_; }
  [[nodiscard]] std::string address() const { return "tcp://127.0.0.1:" + std::to_string(port_); }

  void set_faults(const LinkFaults& f);
  LinkFaults faults() const;
  // Closes every open connection now (a cable pulled out); new connections are accepted.
  void drop_connections();
  [[nodiscard]] int connections_accepted() const { return accepted_; }
  [[nodiscard]] int commands_seen() const { return commands_; }

 private:
  void accept_loop();
  void serve(int fd);
  bool send_reply(int fd, std::string reply);

  ScpiDevice& device_;
  int listen_fd_ = -1;
  std::uint16_t port_ = 0;
  std::atomic<bool> running_{false};
  std::atomic<int> accepted_{0};
  std::atomic<int> commands_{0};
  std::atomic<int> generation_{0};  // bumped by drop_connections()
  std::thread acceptor_;
  mutable std::mutex mutex_;
  struct Session {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  std::list<Session> sessions_;  // finished ones are joined by the accept loop
  LinkFaults faults_;
  bool disconnect_done_ = false;
  int fault_base_ = 0;
  std::mt19937_64 rng_{1};
};

}  // namespace rheovane::sim::instruments
