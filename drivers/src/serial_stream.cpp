#include "rheovane/drivers/serial_stream.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

namespace rheovane::drivers {

bool baud_constant(int baud, unsigned& out) {
  switch (baud) {
    case 9600: out = B9600; return true;
    case 19200: out = B19200; return true;
    case 38400: out = B38400; return true;
    case 57600: out = B57600; return true;
    case 115200: out = B115200; return true;
    case 230400: out = B230400; return true;
    case 460800: out = B460800; return true;
    case 921600: out = B921600; return true;
    default: return false;
  }
}

SerialStream::SerialStream(std::string device_path, int baud) : path_(std::move(device_path)), baud_(baud) {}

SerialStream::~SerialStream() { close(); }

std::string SerialStream::endpoint() const { return "serial://" + path_ + "@" + std::to_string(baud_); }

void SerialStream::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

hal::Outcome SerialStream::open(Deadline) {
  close();
  unsigned speed = 0;
  if (!baud_constant(baud_, speed)) {
    last_error_ = "unsupported baud rate " + std::to_string(baud_);
    return hal::Outcome::failure(hal::Status::error, last_error_);
  }
  int fd = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    last_error_ = "cannot open " + path_ + ": " + std::strerror(errno);
    return hal::Outcome::failure(hal::Status::not_connected, last_error_);
  }
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    last_error_ = path_ + " is not a serial port: " + std::strerror(errno);
    ::close(fd);
    return hal::Outcome::failure(hal::Status::error, last_error_);
  }
  ::cfmakeraw(&tio);  // raw: no echo, no CR/LF translation, 8 data bits
  tio.c_cflag &= ~static_cast<tcflag_t>(PARENB | CSTOPB | CSIZE | CRTSCTS);
  tio.c_cflag |= CS8 | CLOCAL | CREAD;
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
    last_error_ = "cannot configure " + path_ + ": " + std::strerror(errno);
    ::close(fd);
    return hal::Outcome::failure(hal::Status::error, last_error_);
  }
  ::tcflush(fd, TCIOFLUSH);
  fd_ = fd;
  return hal::Outcome::success();
}

hal::Status SerialStream::set_baud(int baud) {
  unsigned speed = 0;
  if (!baud_constant(baud, speed)) return hal::Status::out_of_range;
  baud_ = baud;
  if (fd_ < 0) return hal::Status::ok;
  termios tio{};
  if (::tcgetattr(fd_, &tio) != 0) return hal::Status::error;
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  return ::tcsetattr(fd_, TCSADRAIN, &tio) == 0 ? hal::Status::ok : hal::Status::error;
}

hal::Status SerialStream::write_all(std::span<const std::uint8_t> bytes, Deadline deadline) {
  if (fd_ < 0) return hal::Status::not_connected;
  std::size_t done = 0;
  while (done < bytes.size()) {
    ssize_t w = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (w > 0) {
      done += static_cast<std::size_t>(w);
      continue;
    }
    if (w < 0 && errno != EAGAIN && errno != EINTR) {
      last_error_ = std::string("write failed: ") + std::strerror(errno);
      close();
      return hal::Status::not_connected;
    }
    pollfd p{fd_, POLLOUT, 0};
    if (::poll(&p, 1, poll_timeout_ms(deadline)) == 0 && expired(deadline)) {
      last_error_ = "write timed out";
      return hal::Status::timeout;
    }
  }
  return hal::Status::ok;
}

hal::Status SerialStream::read_some(std::span<std::uint8_t> buffer, std::size_t& n, Deadline deadline) {
  n = 0;
  if (fd_ < 0) return hal::Status::not_connected;
  for (;;) {
    ssize_t r = ::read(fd_, buffer.data(), buffer.size());
    if (r > 0) {
      n = static_cast<std::size_t>(r);
      return hal::Status::ok;
    }
    if (r < 0 && errno != EAGAIN && errno != EINTR) {
      last_error_ = std::string("read failed: ") + std::strerror(errno);
      close();
      return hal::Status::not_connected;
    }
    if (expired(deadline)) {
      last_error_ = "no data before the deadline";
      return hal::Status::timeout;
    }
    pollfd p{fd_, POLLIN, 0};
    int pr = ::poll(&p, 1, poll_timeout_ms(deadline));
    if (pr > 0 && (p.revents & (POLLHUP | POLLERR)) && !(p.revents & POLLIN)) {
      last_error_ = "serial line hung up";
      close();
      return hal::Status::not_connected;
    }
  }
}

void SerialStream::discard_input() {
  if (fd_ >= 0) ::tcflush(fd_, TCIFLUSH);
}

}  // namespace rheovane::drivers
