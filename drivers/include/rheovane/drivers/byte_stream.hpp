#pragma once
// A bidirectional byte stream with deadlines (TCP socket, serial port). Drivers are written
// against this seam; the daemon picks the concrete transport from the config.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "rheovane/drivers/deadline.hpp"
#include "rheovane/hal/status.hpp"

namespace rheovane::drivers {

class ByteStream {
 public:
  virtual ~ByteStream() = default;
  // Opens (or re-opens) the link; the message says why it failed.
  virtual hal::Outcome open(Deadline deadline) = 0;
  virtual void close() = 0;
  [[nodiscard]] virtual bool is_open() const = 0;
  // Writes all bytes or fails (timeout, error); a failed write leaves the stream closed.
  virtual hal::Status write_all(std::span<const std::uint8_t> bytes, Deadline deadline) = 0;
  // Waits up to the deadline for at least one byte; n = bytes read. timeout when none came.
  virtual hal::Status read_some(std::span<std::uint8_t> buffer, std::size_t& n, Deadline deadline) = 0;
  // Discards whatever has arrived and not been read (a late reply must not answer the next query).
  virtual void discard_input() = 0;
  // "tcp://127.0.0.1:5025", "serial:///dev/pts/3@115200".
  [[nodiscard]] virtual std::string endpoint() const = 0;
  // Why the last operation failed (errno text, Asio message).
  [[nodiscard]] virtual std::string last_error() const = 0;
};

}  // namespace rheovane::drivers
