#pragma once
// The result of every instrument call: a status code (ros2_control style, no exceptions on the
// real-time path) plus, on failure, the driver's own words for what went wrong (instrument,
// endpoint, what was asked, what the device said). One type from the drivers up to the sweep,
// so that detail reaches the run file and the client unchanged.
#include <cstdint>
#include <ostream>
#include <string>
#include <string_view>
#include <utility>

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

// Cheap on success: an empty std::string holds no heap memory, so success(), copies and moves
// of a successful Outcome never allocate (tests/hal pins this). A failure carries a message
// that names the instrument and what went wrong; failure() with an empty message is a driver
// defect, and describe() still says at least the status.
struct Outcome {
  Status status = Status::ok;
  std::string message;

  [[nodiscard]] bool ok() const noexcept { return status == Status::ok; }
  static Outcome success() noexcept { return {}; }
  static Outcome failure(Status s, std::string why) { return {s, std::move(why)}; }

  // The message, or the status name when a driver gave none.
  [[nodiscard]] std::string describe() const {
    return message.empty() ? std::string(to_string(status)) : message;
  }

  // Lets call sites and tests compare with a status (`EXPECT_EQ(o, Status::out_of_range)`).
  friend bool operator==(const Outcome& o, Status s) noexcept { return o.status == s; }
  friend std::ostream& operator<<(std::ostream& os, const Outcome& o) {
    os << to_string(o.status);
    if (!o.message.empty()) os << ": " << o.message;
    return os;
  }
};

inline std::ostream& operator<<(std::ostream& os, Status s) { return os << to_string(s); }

}  // namespace rheovane::hal
