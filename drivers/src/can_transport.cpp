#include "rheovane/drivers/can_transport.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdexcept>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

namespace rheovane::drivers {

namespace co = protocols::canopen;
static_assert(sizeof(struct can_frame) == co::wire_size, "struct can_frame is 16 bytes");

namespace {
hal::Status wait_fd(int fd, short events, Deadline deadline) {
  pollfd p{fd, events, 0};
  int r = ::poll(&p, 1, poll_timeout_ms(deadline));
  if (r > 0) return hal::Status::ok;
  return r == 0 ? hal::Status::timeout : hal::Status::error;
}

hal::Status send_bytes(int fd, const co::CanFrame& f, Deadline deadline, std::string& error) {
  if (fd < 0) return hal::Status::not_connected;
  auto w = co::to_wire(f);
  for (;;) {
    ssize_t n = ::send(fd, w.data(), w.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(w.size())) return hal::Status::ok;
    if (n < 0 && (errno == EAGAIN || errno == ENOBUFS || errno == EINTR)) {
      if (wait_fd(fd, POLLOUT, deadline) == hal::Status::timeout) {
        error = "CAN transmit queue full until the deadline (bus off, no ACK?)";
        return hal::Status::timeout;
      }
      continue;
    }
    error = std::string("CAN send failed: ") + std::strerror(errno);
    return hal::Status::error;
  }
}

// Kernel receive stamps (CLOCK_REALTIME) are turned into an age at the time of reading, so the
// caller can subtract it from its own (monotonic) clock.
void enable_kernel_timestamps(int fd) {
  int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);  // best effort: age 0 without it
}

double age_from(msghdr& msg) {
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec rx{}, now{};
      std::memcpy(&rx, CMSG_DATA(c), sizeof rx);
      ::clock_gettime(CLOCK_REALTIME, &now);
      const double age = static_cast<double>(now.tv_sec - rx.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec - rx.tv_nsec);
      return age > 0.0 && age < 60.0 ? age : 0.0;  // a stepped wall clock must not move stamps
    }
  }
  return 0.0;
}

hal::Status receive_bytes(int fd, co::CanFrame& f, Deadline deadline, std::string& error, double& age_s) {
  if (fd < 0) return hal::Status::not_connected;
  std::array<std::uint8_t, 64> buf{};
  alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(timespec)) + 64> control{};
  for (;;) {
    iovec iov{buf.data(), buf.size()};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.data();
    msg.msg_controllen = control.size();
    ssize_t n = ::recvmsg(fd, &msg, MSG_DONTWAIT);
    if (n >= 0) {
      age_s = age_from(msg);
      auto parsed = co::from_wire({buf.data(), static_cast<std::size_t>(n)});
      if (parsed) {
        f = *parsed;
        return hal::Status::ok;
      }
      continue;  // not a classic CAN frame (wrong size, extended id): not for us
    }
    if (errno == ECONNREFUSED) {
      error = "the CAN bus endpoint is gone (virtual bus not running?)";
      return hal::Status::not_connected;
    }
    if (errno != EAGAIN && errno != EINTR) {
      error = std::string("CAN receive failed: ") + std::strerror(errno);
      return hal::Status::error;
    }
    if (expired(deadline)) return hal::Status::timeout;
    wait_fd(fd, POLLIN, deadline);
  }
}
}  // namespace

bool SocketCanTransport::kernel_supports_can() {
  int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

hal::Outcome SocketCanTransport::open() {
  close();
  int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    error_ = std::string("socket(PF_CAN) failed: ") + std::strerror(errno) +
             (errno == EAFNOSUPPORT ? " (no CAN support in this kernel; use canudp:// with the virtual bus)" : "");
    return hal::Outcome::failure(hal::Status::not_connected, error_);
  }
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, ifname_.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) != 0) {
    error_ = "no CAN interface '" + ifname_ + "': " + std::strerror(errno) + " (ip link set " + ifname_ + " up?)";
    ::close(fd);
    return hal::Outcome::failure(hal::Status::not_connected, error_);
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    error_ = "cannot bind to " + ifname_ + ": " + std::strerror(errno);
    ::close(fd);
    return hal::Outcome::failure(hal::Status::not_connected, error_);
  }
  enable_kernel_timestamps(fd);
  fd_ = fd;
  return hal::Outcome::success();
}

void SocketCanTransport::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

hal::Status SocketCanTransport::send(const co::CanFrame& f, Deadline d) { return send_bytes(fd_, f, d, error_); }
hal::Status SocketCanTransport::receive(co::CanFrame& f, Deadline d) { return receive_bytes(fd_, f, d, error_, rx_age_s_); }

hal::Outcome DatagramCanTransport::open() {
  close();
  int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    error_ = std::string("socket failed: ") + std::strerror(errno);
    return hal::Outcome::failure(hal::Status::error, error_);
  }
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port_);
  if (::inet_pton(AF_INET, host_.c_str(), &a.sin_addr) != 1) {
    ::close(fd);
    error_ = "bad address '" + host_ + "'";
    return hal::Outcome::failure(hal::Status::error, error_);
  }
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    error_ = std::string("connect failed: ") + std::strerror(errno);
    ::close(fd);
    return hal::Outcome::failure(hal::Status::not_connected, error_);
  }
  enable_kernel_timestamps(fd);
  fd_ = fd;
  return hal::Outcome::success();
}

void DatagramCanTransport::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

hal::Status DatagramCanTransport::send(const co::CanFrame& f, Deadline d) { return send_bytes(fd_, f, d, error_); }
hal::Status DatagramCanTransport::receive(co::CanFrame& f, Deadline d) { return receive_bytes(fd_, f, d, error_, rx_age_s_); }

std::unique_ptr<CanTransport> make_can_transport(const std::string& address) {
  if (address.rfind("can://", 0) == 0 && address.size() > 6)
    return std::make_unique<SocketCanTransport>(address.substr(6));
  if (address.rfind("canudp://", 0) == 0) {
    std::string rest = address.substr(9);
    auto colon = rest.rfind(':');
    int port = colon == std::string::npos ? -1 : std::atoi(rest.c_str() + colon + 1);
    if (port > 0 && port < 65536)
      return std::make_unique<DatagramCanTransport>(rest.substr(0, colon), static_cast<std::uint16_t>(port));
  }
  throw std::invalid_argument("CAN address '" + address + "' must be can://IFNAME or canudp://HOST:PORT");
}

}  // namespace rheovane::drivers
