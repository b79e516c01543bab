#include "rheovane/drivers/tcp_stream.hpp"

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it

#include <boost/asio.hpp>
#include <optional>
#include <stdexcept>

namespace rheovane::drivers {

namespace asio = boost::asio;
using asio::ip::tcp;

struct TcpStream::Impl {
  asio::io_context io;
  tcp::socket socket{io};

  // Runs io until the started operation completes or the deadline passes; on timeout cancels
  // it and drains the cancellation so the io_context is clean for the next call.
  bool run_until(Deadline deadline, const bool& done) {
    io.restart();
    while (!done) {
      if (io.run_one_until(deadline) == 0 && !done) {
        if (expired(deadline)) {
          boost::system::error_code ignored;
          socket.cancel(ignored);
          io.restart();
          io.run();
          return false;
        }
      }
    }
    return true;
  }
};

TcpStream::TcpStream(std::string host, std::uint16_t port)
    : impl_(std::make_unique<Impl>()), host_(std::move(host)), port_(port) {}

TcpStream::~TcpStream() { close(); }

std::string TcpStream::endpoint() const { return "tcp://" + host_ + ":" + std::to_string(port_); }

bool TcpStream::is_open() const { return impl_->socket.is_open(); }

void TcpStream::close() {
  boost::system::error_code ignored;
  if (impl_->socket.is_open()) {
    impl_->socket.shutdown(tcp::socket::shutdown_both, ignored);
    impl_->socket.close(ignored);
  }
}

hal::Outcome TcpStream::open(Deadline deadline) {
  close();
  boost::system::error_code ec;
  auto address = asio::ip::make_address(host_, ec);
  if (ec) {
    last_error_ = "bad address '" + host_ + "': " + ec.message();
    return hal::Outcome::failure(hal::Status::error, last_error_);
  }
  bool done = false;
  boost::system::error_code result;
  impl_->socket.async_connect(tcp::endpoint(address, port_), [&](const boost::system::error_code& e) {
    result = e;
    done = true;
  });
  if (!impl_->run_until(deadline, done)) {
    close();
    last_error_ = "connect timed out";
    return hal::Outcome::failure(hal::Status::timeout, last_error_);
  }
  if (result) {
    close();
    last_error_ = "connect failed: " + result.message();
    return hal::Outcome::failure(hal::Status::not_connected, last_error_);
  }
  impl_->socket.set_option(tcp::no_delay(true), ec);
  return hal::Outcome::success();
}

hal::Status TcpStream::write_all(std::span<const std::uint8_t> bytes, Deadline deadline) {
  if (!is_open()) return hal::Status::not_connected;
  bool done = false;
  boost::system::error_code result;
  asio::async_write(impl_->socket, asio::buffer(bytes.data(), bytes.size()),
                    [&](const boost::system::error_code& e, std::size_t) {
                      result = e;
                      done = true;
                    });
  if (!impl_->run_until(deadline, done)) {
    last_error_ = "write timed out";
    close();  // a partial write leaves the peer's parser in an unknown state
    return hal::Status::timeout;
  }
  if (result) {
    last_error_ = "write failed: " + result.message();
    close();
    return hal::Status::not_connected;
  }
  return hal::Status::ok;
}

hal::Status TcpStream::read_some(std::span<std::uint8_t> buffer, std::size_t& n, Deadline deadline) {
  n = 0;
  if (!is_open()) return hal::Status::not_connected;
  bool done = false;
  boost::system::error_code result;
  impl_->socket.async_read_some(asio::buffer(buffer.data(), buffer.size()),
                                [&](const boost::system::error_code& e, std::size_t got) {
                                  result = e;
                                  n = got;
                                  done = true;
                                });
  if (!impl_->run_until(deadline, done)) {
    last_error_ = "no reply before the deadline";
    return hal::Status::timeout;
  }
  if (result) {
    last_error_ = result == asio::error::eof ? "connection closed by the instrument" : "read failed: " + result.message();
    close();
    return hal::Status::not_connected;
  }
  return hal::Status::ok;
}

void TcpStream::discard_input() {
  if (!is_open()) return;
  boost::system::error_code ec;
  std::array<std::uint8_t, 512> scratch{};
  while (impl_->socket.available(ec) > 0 && !ec) {
    impl_->socket.read_some(asio::buffer(scratch), ec);
    if (ec) break;
  }
}

std::unique_ptr<TcpStream> make_tcp_stream(const std::string& address) {
  std::string a = address;
  if (a.rfind("tcp://", 0) == 0) a = a.substr(6);
  auto colon = a.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == a.size())
    throw std::invalid_argument("TCP address '" + address + "' must be tcp://HOST:PORT");
  int port = 0;
  try {
    port = std::stoi(a.substr(colon + 1));
  } catch (const std::exception&) {
    port = -1;
  }
  if (port <= 0 || port > 65535) throw std::invalid_argument("TCP address '" + address + "' has no valid port");
  return std::make_unique<TcpStream>(a.substr(0, colon), static_cast<std::uint16_t>(port));
}

}  // namespace rheovane::drivers
