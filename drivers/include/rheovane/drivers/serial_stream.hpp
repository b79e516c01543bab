#pragma once
// Serial port stream (RS232/RS422 through a USB adapter, or a pseudo-terminal in emulation):
// termios raw 8N1 at a given baud rate; reads and writes wait with poll() up to a deadline.
#include <string>

#include "rheovane/drivers/byte_stream.hpp"

namespace rheovane::drivers {

class SerialStream final : public ByteStream {
 public:
  SerialStream(std::string device_path, int baud);
  ~SerialStream() override;
  SerialStream(const SerialStream&) = delete;
  SerialStream& operator=(const SerialStream&) = delete;

  hal::Outcome open(Deadline deadline) override;
  void close() override;
  [[nodiscard]] bool is_open() const override { return fd_ >= 0; }
  hal::Status write_all(std::span<const std::uint8_t> bytes, Deadline deadline) override;
  hal::Status read_some(std::span<std::uint8_t> buffer, std::size_t& n, Deadline deadline) override;
  void discard_input() override;
  [[nodiscard]] std::string endpoint() const override;
  [[nodiscard]] std::string last_error() const override { return last_error_; }
  // Changes the line speed of an open port (the laser answers SET_BAUDRATE at the old rate).
  hal::Status set_baud(int baud);

 private:
  std::string path_;
  int baud_;
  int fd_ = -1;
  std::string last_error_;
};

// The termios speed constant for a baud rate; false when the rate is not a standard one.
bool baud_constant(int baud, unsigned& out);

}  // namespace rheovane::drivers
