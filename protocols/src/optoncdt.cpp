#include "rheovane/protocols/optoncdt.hpp"

#include <cmath>
#include <cstdlib>

namespace rheovane::protocols::optoncdt {

namespace {
void put_word(std::vector<std::uint8_t>& out, std::uint32_t w) {
  out.push_back(static_cast<std::uint8_t>(w >> 24));
  out.push_back(static_cast<std::uint8_t>(w >> 16));
  out.push_back(static_cast<std::uint8_t>(w >> 8));
  out.push_back(static_cast<std::uint8_t>(w));
}
std::uint32_t get_word(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}
constexpr std::size_t max_frame_words = 64;  // longest command/reply we accept (GET_INFO text)
}  // namespace

std::string describe_error(std::uint16_t code) {
  switch (static_cast<SensorError>(code)) {
    case SensorError::no_object: return "no object (or too dark)";
    case SensorError::too_close: return "object too close (below SMR)";
    case SensorError::too_far: return "object too far (beyond EMR)";
    case SensorError::cannot_evaluate: return "measurement cannot be evaluated";
    case SensorError::laser_off: return "laser switched off externally";
    case SensorError::trigger_too_fast: return "trigger too fast";
  }
  return "error code " + std::to_string(code);
}

double value_to_mm(std::uint16_t d, double mr, const DataFormat& f) {
  return (static_cast<double>(d) * 1.02 / f.full_scale - 0.01) * mr;
}

std::optional<std::uint16_t> mm_to_value(double x_mm, double mr, const DataFormat& f) {
  if (!std::isfinite(x_mm) || !(mr > 0)) return std::nullopt;
  double d = std::round((x_mm / mr + 0.01) * f.full_scale / 1.02);
  if (d < 0 || d >= f.first_error) return std::nullopt;
  return static_cast<std::uint16_t>(d);
}

std::array<std::uint8_t, 2> encode_value(std::uint16_t d) {
  return {static_cast<std::uint8_t>(0x80 | ((d >> 7) & 0x7F)), static_cast<std::uint8_t>(d & 0x7F)};
}

std::string encode_ascii_value(std::uint16_t d) {
  std::string digits = std::to_string(d);
  return std::string(digits.size() < 5 ? 5 - digits.size() : 0, ' ') + digits + "\r";
}

std::size_t StreamDecoder::feed(std::span<const std::uint8_t> bytes, std::vector<std::uint16_t>& out) {
  std::size_t n = 0;
  for (std::uint8_t b : bytes) {
    if (b & 0x80) {
      if (have_high_) ++resyncs_;  // previous L byte lost
      have_high_ = true;
      high_ = b;
    } else if (have_high_) {
      out.push_back(static_cast<std::uint16_t>(((high_ & 0x7F) << 7) | (b & 0x7F)));
      have_high_ = false;
      ++n;
    } else {
      ++resyncs_;  // L byte without its H byte
    }
  }
  return n;
}

std::optional<std::uint32_t> scan_rate_code(double hz) {
  const double rates[] = {1500, 1000, 750, 375, 50};
  for (std::uint32_t i = 0; i < 5; ++i)
    if (hz == rates[i]) return i;
  return std::nullopt;
}

std::optional<double> scan_rate_hz(std::uint32_t code) {
  const double rates[] = {1500, 1000, 750, 375, 50};
  if (code < 5) return rates[code];
  return std::nullopt;
}

std::optional<std::uint32_t> baud_code(int baud) {
  const int bauds[] = {115200, 57600, 38400, 19200, 9600};
  for (std::uint32_t i = 0; i < 5; ++i)
    if (baud == bauds[i]) return i;
  return std::nullopt;
}

std::optional<int> baud_from_code(std::uint32_t code) {
  const int bauds[] = {115200, 57600, 38400, 19200, 9600};
  if (code < 5) return bauds[code];
  return std::nullopt;
}

std::vector<std::uint8_t> encode_command(const CommandFrame& c) {
  std::vector<std::uint8_t> out;
  put_word(out, preamble);
  put_word(out, ild1);
  put_word(out, (std::uint32_t{c.command} << 16) | static_cast<std::uint32_t>(2 + c.params.size()));
  for (std::uint32_t p : c.params) put_word(out, p);
  return out;
}

std::vector<std::uint8_t> encode_reply(const Reply& r) {
  std::vector<std::uint8_t> out;
  std::size_t words = (r.data.size() + 3) / 4;
  put_word(out, ild1);
  std::uint16_t flags = reply_flag | (r.error ? error_flag : 0);
  put_word(out, (std::uint32_t{static_cast<std::uint16_t>(r.command | flags)} << 16) |
                    static_cast<std::uint32_t>(2 + words));
  std::size_t start = out.size();
  out.insert(out.end(), r.data.begin(), r.data.end());
  out.resize(start + words * 4, 0);
  put_word(out, reply_trailer);
  return out;
}

std::optional<CommandFrame> CommandParser::feed(std::uint8_t byte) {
  buf_.push_back(byte);
  // Re-align: the buffer must always be a prefix of "+++\rILD1..." or "---R".
  for (;;) {
    static const std::uint8_t head[8] = {'+', '+', '+', '\r', 'I', 'L', 'D', '1'};
    static const std::uint8_t query[4] = {'-', '-', '-', 'R'};
    bool frame_prefix = true, query_prefix = true;
    for (std::size_t i = 0; i < buf_.size() && i < 8; ++i) frame_prefix &= buf_[i] == head[i];
    for (std::size_t i = 0; i < buf_.size() && i < 4; ++i) query_prefix &= buf_[i] == query[i];
    if (query_prefix && buf_.size() == 4) {
      buf_.clear();
      return CommandFrame{cmd::protocol_query, {}};
    }
    if (frame_prefix || query_prefix) break;
    buf_.erase(buf_.begin());
    ++skipped_;
    if (buf_.empty()) return std::nullopt;
  }
  if (buf_.size() < 12 || buf_[0] != '+') return std::nullopt;
  std::uint32_t w = get_word(&buf_[8]);
  std::size_t len = w & 0xFFFF;
  if (len < 2 || len > max_frame_words) {
    buf_.erase(buf_.begin());
    ++skipped_;
    return std::nullopt;
  }
  std::size_t total = 12 + (len - 2) * 4;
  if (buf_.size() < total) return std::nullopt;
  CommandFrame c{static_cast<std::uint16_t>(w >> 16), {}};
  for (std::size_t i = 12; i < total; i += 4) c.params.push_back(get_word(&buf_[i]));
  buf_.clear();
  return c;
}

std::optional<Reply> ReplyParser::feed(std::uint8_t byte) {
  if (byte >= 0x20 && byte < 0x7F) {
    recent_ += static_cast<char>(byte);
    if (recent_.size() > 16) recent_.erase(0, recent_.size() - 16);
    if (recent_.find(boot_marker) != std::string::npos) boot_seen_ = true;
    for (std::string_view p : {protocol_reply_ild1401, protocol_reply_ild1402})
      if (recent_.find(p) != std::string::npos) protocol_ = std::string(p);
  }
  buf_.push_back(byte);
  static const std::uint8_t head[4] = {'I', 'L', 'D', '1'};
  while (!buf_.empty()) {
    bool prefix = true;
    for (std::size_t i = 0; i < buf_.size() && i < 4; ++i) prefix &= buf_[i] == head[i];
    if (prefix) break;
    buf_.erase(buf_.begin());
  }
  if (buf_.size() < 8) return std::nullopt;
  std::uint32_t w = get_word(&buf_[4]);
  std::uint16_t code = static_cast<std::uint16_t>(w >> 16);
  std::size_t len = w & 0xFFFF;
  if (!(code & reply_flag) || len < 2 || len > max_frame_words) {
    buf_.erase(buf_.begin());  // "ILD1" inside something else
    return std::nullopt;
  }
  std::size_t total = 8 + (len - 2) * 4 + 4;
  if (buf_.size() < total) return std::nullopt;
  if (get_word(&buf_[total - 4]) != reply_trailer) {
    buf_.erase(buf_.begin());
    return std::nullopt;
  }
  Reply r;
  r.command = static_cast<std::uint16_t>(code & ~(reply_flag | error_flag));
  r.error = (code & error_flag) != 0;
  r.data.assign(buf_.begin() + 8, buf_.begin() + static_cast<std::ptrdiff_t>(total - 4));
  buf_.clear();
  return r;
}

namespace {
// The positive number after `key` in the GET_INFO text, when there is one.
std::optional<double> info_number(std::span<const std::uint8_t> data, std::string_view key) {
  std::string text(data.begin(), data.end());
  auto pos = text.find(key);
  if (pos == std::string::npos) return std::nullopt;
  const char* start = text.c_str() + pos + key.size();
  char* end = nullptr;
  double v = std::strtod(start, &end);
  if (end == start || !(v > 0)) return std::nullopt;
  return v;
}
}  // namespace

std::optional<double> info_measuring_range_mm(std::span<const std::uint8_t> data) { return info_number(data, "MR:"); }

std::optional<double> info_scan_rate_hz(std::span<const std::uint8_t> data) { return info_number(data, "Scanrate:"); }

}  // namespace rheovane::protocols::optoncdt
