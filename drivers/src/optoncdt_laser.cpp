#include "rheovane/drivers/optoncdt_laser.hpp"

#include <array>
#include <cmath>

#include "rheovane/drivers/driver_error.hpp"

namespace rheovane::drivers {

namespace o = protocols::optoncdt;

OptoNcdtLaser::OptoNcdtLaser(OptoNcdtConfig config, std::unique_ptr<ByteStream> stream, hal::Clock& clock)
    : config_(std::move(config)),
      stream_(std::move(stream)),
      clock_(clock),
      endpoint_(stream_->endpoint()),
      ring_(config_.buffer_capacity),
      stamper_(config_.scan_rate_hz),
      backoff_(config_.backoff_initial, config_.backoff_max) {}

OptoNcdtLaser::~OptoNcdtLaser() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

double OptoNcdtLaser::resolution_m() const { return config_.measuring_range_mm * 1.02 / format_.full_scale * 1e-3; }

namespace {
std::string ms(Millis d) { return std::to_string(d.count()) + " ms"; }
}  // namespace

std::string OptoNcdtLaser::command_name(std::uint16_t c) const {
  switch (c) {
    case o::cmd::dat_out_off: return "DAT_OUT_OFF";
    case o::cmd::dat_out_on: return "DAT_OUT_ON";
    case o::cmd::set_output_channel: return "SET_OUTPUT_CHANNEL";
    case o::cmd::ascii_output: return "ASCII_OUTPUT";
    case o::cmd::set_scanrate: return "SET_SCANRATE";
    case o::cmd::get_info: return "GET_INFO";
    default: return "command 0x" + std::to_string(c);
  }
}

void OptoNcdtLaser::set_error(const std::string& e) {
  std::lock_guard lock(mutex_);
  last_error_ = e;
}

std::string OptoNcdtLaser::last_error() const {
  std::lock_guard lock(mutex_);
  return last_error_;
}

OptoNcdtLaser::Stats OptoNcdtLaser::stats() const {
  std::lock_guard lock(mutex_);
  Stats s = stats_;
  s.lost = ring_.lost();
  return s;
}

hal::Outcome OptoNcdtLaser::exchange(std::uint16_t command, std::vector<std::uint32_t> params, o::Reply* out) {
  std::string name = command_name(command);
  auto frame = o::encode_command({command, std::move(params)});
  Deadline deadline = deadline_in(config_.command_timeout);
  if (hal::Status s = stream_->write_all(frame, deadline); s != hal::Status::ok)
    return hal::Outcome::failure(s, describe_failure(config_.name, endpoint_, name, "write failed: " + stream_->last_error()));
  o::ReplyParser parser;
  std::array<std::uint8_t, 256> buf{};
  for (;;) {
    std::size_t n = 0;
    hal::Status s = stream_->read_some(buf, n, deadline);
    if (s != hal::Status::ok) {
      std::string what = s == hal::Status::timeout ? "no reply within " + ms(config_.command_timeout) : stream_->last_error();
      return hal::Outcome::failure(s, describe_failure(config_.name, endpoint_, name, what));
    }
    for (std::size_t i = 0; i < n; ++i) {
      auto r = parser.feed(buf[i]);
      if (!r || r->command != command) continue;
      pending_.assign(buf.begin() + static_cast<std::ptrdiff_t>(i) + 1, buf.begin() + static_cast<std::ptrdiff_t>(n));
      if (r->error)
        return hal::Outcome::failure(hal::Status::error,
                                     describe_failure(config_.name, endpoint_, name, "sensor replied with an error"));
      if (out) *out = std::move(*r);
      return hal::Outcome::success();
    }
  }
}

// "---R" before any frame: the reply says which command protocol the sensor runs. The ILD1401
// protocol has other frames, 12-bit values, 38400 Bd and a fixed 1000 Hz; this driver speaks
// the ILD1402 protocol only, so it says how to switch rather than misread the values.
hal::Outcome OptoNcdtLaser::detect_protocol() {
  const auto* q = reinterpret_cast<const std::uint8_t*>(o::protocol_query_text.data());
  Deadline deadline = deadline_in(config_.command_timeout);
  if (hal::Status s = stream_->write_all({q, o::protocol_query_text.size()}, deadline); s != hal::Status::ok)
    return hal::Outcome::failure(s, describe_failure(config_.name, endpoint_, "---R", "write failed: " + stream_->last_error()));
  o::ReplyParser parser;
  std::array<std::uint8_t, 256> buf{};
  while (parser.protocol_reply().empty()) {
    std::size_t n = 0;
    hal::Status s = stream_->read_some(buf, n, deadline);
    if (s != hal::Status::ok)
      return hal::Outcome::failure(
          s, describe_failure(config_.name, endpoint_, "---R",
                              s == hal::Status::timeout
                                  ? "no reply within " + ms(config_.command_timeout) +
                                        ": no sensor, the wrong port, or another baud rate (the ILD1402 protocol "
                                        "runs at 115200 Bd unless changed, the ILD1401 protocol at 38400 Bd)"
                                  : stream_->last_error()));
    for (std::size_t i = 0; i < n; ++i) (void)parser.feed(buf[i]);
  }
  if (parser.protocol_reply() == o::protocol_reply_ild1402) return hal::Outcome::success();
  return hal::Outcome::failure(
      hal::Status::error,
      describe_failure(config_.name, endpoint_, "---R",
                       "sensor answers " + parser.protocol_reply() +
                           ": it runs the ILD1401 data protocol (12-bit values, 38400 Bd, 1000 Hz, ILD1401 command "
                           "frames), which this driver does not speak; switch it to the ILD1402 protocol "
                           "(SET_CIMODE_1402, ILD1402 manual section 8.2.9) and start again"));
}

// After SET_SCANRATE's reply the sensor reboots, prints its boot text (with "CI140x") and
// switches its data output back on by itself. The boot is over at the first data byte (bit 7
// set) after the marker, or when the line has been quiet for boot_quiet after it; only then
// does the sensor take the next command.
hal::Outcome OptoNcdtLaser::await_boot() {
  o::ReplyParser parser;
  const Deadline give_up = deadline_in(config_.boot_timeout);
  std::vector<std::uint8_t> bytes = std::move(pending_);
  pending_.clear();
  std::array<std::uint8_t, 256> buf{};
  for (;;) {
    for (std::uint8_t b : bytes) {
      const bool marker_before = parser.saw_boot_text();
      (void)parser.feed(b);
      if (marker_before && (b & 0x80)) return hal::Outcome::success();  // data output is back on
    }
    const bool marker = parser.saw_boot_text();
    const Deadline quiet = deadline_in(config_.boot_quiet);
    std::size_t n = 0;
    hal::Status s = stream_->read_some(buf, n, marker ? std::min(quiet, give_up) : give_up);
    if (s == hal::Status::timeout && marker) return hal::Outcome::success();  // the text has ended
    if (s != hal::Status::ok)
      return hal::Outcome::failure(
          s, describe_failure(config_.name, endpoint_, "SET_SCANRATE",
                              s == hal::Status::timeout
                                  ? "no boot text (\"CI140x\") within " + ms(config_.boot_timeout) + " after the reply"
                                  : stream_->last_error()));
    bytes.assign(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  }
}

// GET_INFO: the measuring range must be the configured one; the scan rate is returned (0 when
// the text has none) so that SET_SCANRATE, which reboots the sensor, is sent only when needed.
hal::Outcome OptoNcdtLaser::read_info(double& scan_rate_hz) {
  o::Reply info;
  if (auto r = exchange(o::cmd::get_info, {}, &info); !r.ok()) return r;
  scan_rate_hz = o::info_scan_rate_hz(info.data).value_or(0.0);
  if (!config_.check_info) return hal::Outcome::success();
  auto mr = o::info_measuring_range_mm(info.data);
  if (mr && std::fabs(*mr - config_.measuring_range_mm) <= 1e-9) return hal::Outcome::success();
  return hal::Outcome::failure(
      hal::Status::error,
      describe_failure(config_.name, endpoint_, "GET_INFO",
                       "sensor says MR " + (mr ? std::to_string(*mr) : std::string("?")) + " mm, config says " +
                           std::to_string(config_.measuring_range_mm) + " mm; fix measuring_range_mm"));
}

// SET_SCANRATE only when GET_INFO reports another rate: it reboots the sensor, and a restart
// that rebooted it each time could keep it rebooting.
hal::Outcome OptoNcdtLaser::ensure_scan_rate(std::uint32_t code, double reported_hz) {
  if (reported_hz == config_.scan_rate_hz) return hal::Outcome::success();
  if (auto r = exchange(o::cmd::set_scanrate, {code}); !r.ok()) return r;
  if (auto r = await_boot(); !r.ok()) return r;
  // Booted with its data output on: stop it again before the next reply is looked for.
  if (auto r = exchange(o::cmd::dat_out_off, {}); !r.ok()) return r;
  stream_->discard_input();
  double now_hz = 0.0;
  if (auto r = read_info(now_hz); !r.ok()) return r;
  if (now_hz == 0.0 || now_hz == config_.scan_rate_hz) return hal::Outcome::success();
  return hal::Outcome::failure(hal::Status::error,
                               describe_failure(config_.name, endpoint_, "SET_SCANRATE",
                                                "after the reboot GET_INFO reports " + std::to_string(now_hz) +
                                                    " Hz, not the " + std::to_string(config_.scan_rate_hz) + " Hz set"));
}

hal::Outcome OptoNcdtLaser::startup() {
  streaming_ = false;
  pending_.clear();
  if (!stream_->is_open()) {
    hal::Outcome o = stream_->open(deadline_in(config_.command_timeout));
    if (!o.ok())
      return hal::Outcome::failure(o.status, describe_failure(config_.name, endpoint_, "", "cannot open: " + o.message));
  }
  auto rate = o::scan_rate_code(config_.scan_rate_hz);
  if (!rate)
    return hal::Outcome::failure(hal::Status::out_of_range,
                                 describe_failure(config_.name, endpoint_, "SET_SCANRATE",
                                                  "scan rate " + std::to_string(config_.scan_rate_hz) +
                                                      " Hz is not one of 1500, 1000, 750, 375, 50"));
  if (auto r = detect_protocol(); !r.ok()) return r;
  // A running stream would bury the replies: stop it first, then start clean.
  if (auto r = exchange(o::cmd::dat_out_off, {}); !r.ok()) return r;
  stream_->discard_input();
  if (auto r = exchange(o::cmd::set_output_channel, {1}); !r.ok()) return r;
  if (auto r = exchange(o::cmd::ascii_output, {0}); !r.ok()) return r;
  double reported_hz = 0.0;
  if (auto r = read_info(reported_hz); !r.ok()) return r;
  if (auto r = ensure_scan_rate(*rate, reported_hz); !r.ok()) return r;
  if (auto r = exchange(o::cmd::dat_out_on, {}); !r.ok()) return r;
  decoder_.reset();
  stamper_.restart();
  streaming_ = true;
  link_status_ = static_cast<std::uint8_t>(hal::Status::ok);
  if (!pending_.empty()) {
    decode(pending_, clock_.now_s());
    pending_.clear();
  }
  return hal::Outcome::success();
}

hal::Outcome OptoNcdtLaser::init() {
  if (thread_.joinable()) {
    running_ = false;
    thread_.join();
  }
  hal::Outcome o = startup();
  if (!o.ok()) {
    set_error(o.message);
    return o;
  }
  running_ = true;
  thread_ = std::thread([this] { reader(); });
  return o;
}

void OptoNcdtLaser::flag(double t, const std::string& why, hal::Status status) {
  ring_.push({t, std::nan(""), false});
  link_status_ = static_cast<std::uint8_t>(status);
  std::lock_guard lock(mutex_);
  ++stats_.flagged;
  last_error_ = why;
}

void OptoNcdtLaser::decode(std::span<const std::uint8_t> bytes, double t_rx) {
  std::vector<std::uint16_t> words;
  decoder_.feed(bytes, words);
  std::uint64_t flagged = 0;
  std::uint16_t last_code = 0;
  for (std::size_t i = 0; i < words.size(); ++i) {
    double t = stamper_.stamp(t_rx, i, words.size());
    std::uint16_t d = words[i];
    if (o::is_error(d, format_)) {
      ring_.push({t, std::nan(""), false});
      ++flagged;
      last_code = d;
      continue;
    }
    double x = o::value_to_mm(d, config_.measuring_range_mm, format_);
    ring_.push({t, config_.sign * (x - config_.reference_mm) * 1e-3, true});
  }
  std::lock_guard lock(mutex_);
  stats_.values += words.size();
  stats_.flagged += flagged;
  stats_.resyncs = decoder_.resyncs();
  if (last_code)
    last_error_ = describe_failure(config_.name, endpoint_, "",
                                   "sensor reports " + o::describe_error(last_code) + " (code " +
                                       std::to_string(last_code) + "); samples flagged");
}

void OptoNcdtLaser::reader() {
  std::array<std::uint8_t, 1024> buf{};
  double last_byte = clock_.now_s();
  while (running_) {
    if (!streaming_) {
      if (!backoff_.ready()) {
        std::this_thread::sleep_for(Millis(5));
        continue;
      }
      hal::Outcome o = startup();
      if (o.ok()) {
        backoff_.succeeded();
        last_byte = clock_.now_s();
        std::lock_guard lock(mutex_);
        ++stats_.restarts;
      } else {
        backoff_.failed();
        set_error(o.message + " (restarting the stream, next try in " +
                  std::to_string(backoff_.current_delay().count()) + " ms)");
      }
      continue;
    }
    std::size_t n = 0;
    hal::Status s = stream_->read_some(buf, n, deadline_in(Millis(20)));
    double now = clock_.now_s();
    if (s == hal::Status::ok) {
      last_byte = now;
      decode({buf.data(), n}, now);
    } else if (s == hal::Status::timeout) {
      if (now - last_byte > std::chrono::duration<double>(config_.stall_timeout).count()) {
        flag(now, describe_failure(config_.name, endpoint_, "",
                                   "no data for " + std::to_string(config_.stall_timeout.count()) +
                                       " ms while streaming; cable, power or RS422 output channel?"),
             hal::Status::timeout);
        std::lock_guard lock(mutex_);
        ++stats_.stalls;
        streaming_ = false;
      }
    } else {
      flag(now, describe_failure(config_.name, endpoint_, "", "serial line lost: " + stream_->last_error()),
           hal::Status::not_connected);
      stream_->close();
      streaming_ = false;
    }
  }
}

hal::ReadResult OptoNcdtLaser::read(std::span<hal::Sample> out) {
  hal::ReadResult r;
  std::uint64_t lost = 0;
  r.count = static_cast<std::uint32_t>(ring_.drain(out, r.more, lost));
  hal::Status s = streaming_ ? hal::Status::ok : static_cast<hal::Status>(link_status_.load());
  if (!running_) s = hal::Status::not_connected;
  if (lost > 0 && s == hal::Status::ok) s = hal::Status::error;  // overflow: caller too slow
  r.status_code = static_cast<std::uint8_t>(s);
  return r;
}

hal::Outcome OptoNcdtLaser::safe_off() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
  streaming_ = false;
  if (!stream_->is_open()) return hal::Outcome::success();  // nothing streaming to us
  hal::Outcome o = exchange(o::cmd::dat_out_off, {});
  if (!o.ok()) set_error(o.message);
  return o;
}

}  // namespace rheovane::drivers
