#pragma once
// The instrument side of SCPI: a device model that takes program messages and produces
// response messages, with the IEEE 488.2 common commands and the SYST:ERR? queue. Transport
// free, so the same model serves TCP 5025, a pty, or the USBTMC bulk seam.
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>

#include "rheovane/protocols/scpi.hpp"

namespace rheovane::sim::instruments {

// Thrown by a device handler: becomes an entry in the error queue.
struct ScpiExecError : std::runtime_error {
  ScpiExecError(int c, const std::string& m) : std::runtime_error(m), code(c) {}
  int code;
};

class ScpiDevice {
 public:
  explicit ScpiDevice(protocols::scpi::Identity identity) : identity_(std::move(identity)) {}
  virtual ~ScpiDevice() = default;

  // One program message in; the response message out (several query replies joined by ';'),
  // or nullopt when it holds no query (or the query failed: the error is queued instead).
  std::optional<std::string> handle_line(std::string_view line);
  void push_error(int code, const std::string& message);
  // Commands whose header matches `pattern` fail with (code, message) instead of running.
  void inject_error(std::string pattern, int code, std::string message);
  [[nodiscard]] std::size_t queued_errors() const;

 protected:
  // Returns false when the header is unknown. For queries, sets reply. Throws ScpiExecError.
  virtual bool execute(const protocols::scpi::Command& c, std::string& reply) = 0;
  virtual void reset() = 0;  // *RST
  static double number_param(const protocols::scpi::Command& c, std::size_t i, double min_v, double max_v);
  static bool bool_param(const protocols::scpi::Command& c, std::size_t i);

 private:
  bool common(const protocols::scpi::Command& c, std::string& reply);

  protocols::scpi::Identity identity_;
  mutable std::mutex mutex_;
  std::deque<protocols::scpi::ErrorEntry> errors_;
  std::string inject_pattern_;
  int inject_code_ = 0;
  std::string inject_message_;
};

}  // namespace rheovane::sim::instruments
