#pragma once
// Status codes returned on the real-time path instead of exceptions (ros2_control style).
#include <cstdint>
#include <string>
#include <string_view>

namespace rheovane::hal {

enum class Status : std::uint8_t { ok, error, timeout, not_connected, out_of_range };

constexpr std::string_view to_string(Status s) {
  switch (s) {
    case Status::ok: return "ok";
    case Status::error: return "error";
    case Status::timeout: return "timeout";
    case Status::not_connected: return "not_connected";
    case Status::out_of_range: return "out_of_range";
  }
  return "unknown";
}

// Outcome of a non-real-time call (init, configure, safe_off): a status plus a message that
// names the instrument and what went wrong.
struct Outcome {
  Status status = Status::ok;
  std::string message;

  [[nodiscard]] bool ok() const { return status == Status::ok; }
  static Outcome success() { return {}; }
  static Outcome failure(Status s, std::string why) { return {s, std::move(why)}; }
};

}  // namespace rheovane::hal
