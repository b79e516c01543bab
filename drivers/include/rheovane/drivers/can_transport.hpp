#pragma once
// CAN frame transports. SocketCAN (PF_CAN raw, "can://can0" or "can://vcan0") on hardware;
// where the kernel has no CAN (socket(PF_CAN) fails with EAFNOSUPPORT on these machines) a
// datagram stand-in ("canudp://127.0.0.1:PORT") carries the same 16-byte struct can_frame over
// loopback UDP to the virtual bus. Drivers see only CanTransport.
#include <memory>
#include <string>

#include "rheovane/drivers/deadline.hpp"
#include "rheovane/hal/status.hpp"
#include "rheovane/protocols/canopen.hpp"

namespace rheovane::drivers {

class CanTransport {
 public:
  virtual ~CanTransport() = default;
  virtual hal::Outcome open() = 0;
  virtual void close() = 0;
  [[nodiscard]] virtual bool is_open() const = 0;
  virtual hal::Status send(const protocols::canopen::CanFrame& f, Deadline deadline) = 0;
  // Waits for one frame until the deadline (timeout when none).
  virtual hal::Status receive(protocols::canopen::CanFrame& f, Deadline deadline) = 0;
  // How long before the last successful receive() the kernel took that frame in (SO_TIMESTAMPNS),
  // so a frame that waited in the socket buffer is stamped when it arrived, not when read. 0
  // where the transport has no kernel stamp.
  [[nodiscard]] virtual double last_receive_age_s() const { return 0.0; }
  [[nodiscard]] virtual std::string endpoint() const = 0;
  [[nodiscard]] virtual std::string last_error() const = 0;
};

class SocketCanTransport final : public CanTransport {
 public:
  explicit SocketCanTransport(std::string interface_name) : ifname_(std::move(interface_name)) {}
  ~SocketCanTransport() override { close(); }
  hal::Outcome open() override;
  void close() override;
  [[nodiscard]] bool is_open() const override { return fd_ >= 0; }
  hal::Status send(const protocols::canopen::CanFrame& f, Deadline deadline) override;
  hal::Status receive(protocols::canopen::CanFrame& f, Deadline deadline) override;
  [[nodiscard]] std::string endpoint() const override { return "can://" + ifname_; }
  [[nodiscard]] std::string last_error() const override { return error_; }
  [[nodiscard]] double last_receive_age_s() const override { return rx_age_s_; }
  // True when this kernel can open a PF_CAN socket at all (tests skip SocketCAN otherwise).
  static bool kernel_supports_can();

 private:
  std::string ifname_;
  int fd_ = -1;
  std::string error_;
  double rx_age_s_ = 0.0;
};

class DatagramCanTransport final : public CanTransport {
 public:
  DatagramCanTransport(std::string host, std::uint16_t port) : host_(std::move(host)), port_(port) {}
  ~DatagramCanTransport() override { close(); }
  hal::Outcome open() override;
  void close() override;
  [[nodiscard]] bool is_open() const override { return fd_ >= 0; }
  hal::Status send(const protocols::canopen::CanFrame& f, Deadline deadline) override;
  hal::Status receive(protocols::canopen::CanFrame& f, Deadline deadline) override;
  [[nodiscard]] std::string endpoint() const override { return "canudp://" + host_ + ":" + std::to_string(port_); }
  [[nodiscard]] std::string last_error() const override { return error_; }
  [[nodiscard]] double last_receive_age_s() const override { return rx_age_s_; }

 private:
  std::string host_;
  std::uint16_t port_;
  int fd_ = -1;
  std::string error_;
  double rx_age_s_ = 0.0;
};

// "can://IFNAME" or "canudp://HOST:PORT"; throws std::invalid_argument naming the text.
std::unique_ptr<CanTransport> make_can_transport(const std::string& address);

}  // namespace rheovane::drivers
