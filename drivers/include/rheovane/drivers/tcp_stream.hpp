#pragma once
// TCP client stream on Boost.Asio with a deadline on connect, read and write (raw SCPI on
// port 5025, LXI). Each blocking call runs the private io_context until the deadline and
// cancels the operation when it passes.
#include <cstdint>
#include <memory>
#include <string>

#include "rheovane/drivers/byte_stream.hpp"

namespace rheovane::drivers {

class TcpStream final : public ByteStream {
 public:
  TcpStream(std::string host, std::uint16_t port);
  ~TcpStream() override;
  TcpStream(const TcpStream&) = delete;
  TcpStream& operator=(const TcpStream&) = delete;

  hal::Outcome open(Deadline deadline) override;
  void close() override;
  [[nodiscard]] bool is_open() const override;
  hal::Status write_all(std::span<const std::uint8_t> bytes, Deadline deadline) override;
  hal::Status read_some(std::span<std::uint8_t> buffer, std::size_t& n, Deadline deadline) override;
  void discard_input() override;
  [[nodiscard]] std::string endpoint() const override;
  [[nodiscard]] std::string last_error() const override { return last_error_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string host_;
  std::uint16_t port_;
  std::string last_error_;
};

// Parses "tcp://host:port" (or "host:port"); throws std::invalid_argument naming the text.
std::unique_ptr<TcpStream> make_tcp_stream(const std::string& address);

}  // namespace rheovane::drivers
