#include "rheovane/sim/instruments/virtual_laser.hpp"


#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <stdexcept>
#include <termios.h>
#include <unistd.h>

#include "raw_pty.hpp"

namespace rheovane::sim::instruments {

namespace o = protocols::optoncdt;

namespace {
// Delta Z the model has not delivered for this long means its laser is silent, not just a
// sample or two late.
constexpr double model_silence_s = 0.05;
}  // namespace

VirtualLaser::VirtualLaser(RigHost* rig, VirtualLaserConfig config)
    : rig_(rig), config_(std::move(config)),
      format_(config_.ild1401_protocol ? o::DataFormat::ild1401() : o::DataFormat::ild1402()) {
  status_.scan_rate_hz = config_.ild1401_protocol ? 1000.0 : config_.scan_rate_hz;
  // The ILD1401 protocol has no data-output switch: its RS422 output runs continuously.
  status_.streaming = status_.rs422 = config_.ild1401_protocol;
  RawPty pty = open_raw_pty("virtual laser");
  master_ = pty.master;
  slave_keepalive_ = pty.slave_keepalive;
  slave_path_ = pty.slave_path;
}

VirtualLaser::~VirtualLaser() {
  stop();
  if (slave_keepalive_ >= 0) ::close(slave_keepalive_);
  if (master_ >= 0) ::close(master_);
}

double VirtualLaser::own_now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - origin_).count();
}

void VirtualLaser::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { run(); });
}

void VirtualLaser::stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

void VirtualLaser::set_faults(const LinkFaults& f) {
  std::lock_guard lock(mutex_);
  faults_ = f;
  rng_.seed(f.seed);
}

VirtualLaser::Status VirtualLaser::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

void VirtualLaser::write_bytes(const std::uint8_t* p, std::size_t n, bool faultable) {
  std::vector<std::uint8_t> out(p, p + n);
  if (faultable) {
    std::lock_guard lock(mutex_);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<std::uint8_t> kept;
    for (std::uint8_t b : out) {
      ++faulted_bytes_;
      if (faults_.drop_every > 0 && faulted_bytes_ % static_cast<std::uint64_t>(faults_.drop_every) == 0) continue;
      if (faults_.garble_every > 0 && faulted_bytes_ % static_cast<std::uint64_t>(faults_.garble_every) == 0) b ^= 0x80;
      if (faults_.drop_probability > 0 && u(rng_) < faults_.drop_probability) continue;
      if (faults_.garble_probability > 0 && u(rng_) < faults_.garble_probability) b ^= 0x80;
      kept.push_back(b);
    }
    out.swap(kept);
  }
  // Non-blocking: with nobody reading, a serial line loses bytes; so does this one.
  std::size_t done = 0;
  while (done < out.size()) {
    ssize_t w = ::write(master_, out.data() + done, out.size() - done);
    if (w <= 0) break;
    done += static_cast<std::size_t>(w);
  }
}

std::uint16_t VirtualLaser::value_at(double t, RigHost::Pick pick) {
  auto dz = rig_ ? rig_->displacement_at(t, pick) : std::optional<TimedValue>(TimedValue{t, 0.0, true});
  if (!dz || !dz->valid) return static_cast<std::uint16_t>(o::SensorError::cannot_evaluate);
  double x_mm = config_.reference_mm + config_.sign * dz->value * 1e3;
  auto d = o::mm_to_value(x_mm, config_.measuring_range_mm, format_);
  if (!d) return static_cast<std::uint16_t>(x_mm < 0 ? o::SensorError::too_close : o::SensorError::too_far);
  if (config_.ild1401_protocol && *d >= format_.first_error) return format_.first_error;
  return *d;
}

void VirtualLaser::handle(const o::CommandFrame& c) {
  auto reply = [&](std::vector<std::uint8_t> data = {}, bool error = false) {
    auto bytes = o::encode_reply({c.command, error, std::move(data)});
    write_bytes(bytes.data(), bytes.size(), false);
  };
  auto param = [&]() -> std::optional<std::uint32_t> {
    if (c.params.size() != 1) return std::nullopt;
    return c.params[0];
  };
  std::unique_lock lock(mutex_);
  // ILD1402-protocol frames mean nothing to a sensor in the ILD1401 protocol.
  if (config_.ild1401_protocol && c.command != o::cmd::protocol_query) return;
  switch (c.command) {
    case o::cmd::protocol_query: {
      lock.unlock();
      std::string_view r = config_.ild1401_protocol ? o::protocol_reply_ild1401 : o::protocol_reply_ild1402;
      write_bytes(reinterpret_cast<const std::uint8_t*>(r.data()), r.size(), false);
      return;
    }
    case o::cmd::dat_out_on:
      status_.streaming = true;
      stream_t0_ = own_now();
      stream_sent_ = 0;
      break;
    case o::cmd::dat_out_off: status_.streaming = false; break;
    case o::cmd::set_output_channel:
      if (!param() || *param() > 1) return lock.unlock(), reply({}, true);
      status_.rs422 = *param() == 1;
      break;
    case o::cmd::ascii_output:
      if (!param() || *param() > 1) return lock.unlock(), reply({}, true);
      status_.ascii = *param() == 1;
      break;
    case o::cmd::set_scanrate: {
      auto hz = param() ? o::scan_rate_hz(*param()) : std::nullopt;
      if (!hz) return lock.unlock(), reply({}, true);
      status_.scan_rate_hz = *hz;
      booting_until_ = own_now() + config_.boot_time_s;  // replies, then reboots
      boot_lines_sent_ = 0;
      next_boot_line_at_ = booting_until_;
      ++status_.reboots;
      break;
    }
    case o::cmd::get_info: {
      std::string text = config_.model + "\r\nMR: " + std::to_string(static_cast<int>(config_.measuring_range_mm)) +
                         "\r\nScanrate: " + std::to_string(static_cast<int>(status_.scan_rate_hz)) + "Hz\r\n";
      lock.unlock();
      reply(std::vector<std::uint8_t>(text.begin(), text.end()));
      return;
    }
    case o::cmd::laser_on:
    case o::cmd::laser_off:
    case o::cmd::set_av:
    case o::cmd::set_default:
    case o::cmd::get_settings:
    case o::cmd::output_mode:
    case o::cmd::output_time:
    case o::cmd::ext_input_mode:
      break;  // accepted; not modelled
    default:
      lock.unlock();
      reply({}, true);
      return;
  }
  lock.unlock();
  reply();
}

void VirtualLaser::stream_due(double now) {
  Status s;
  LinkFaults f;
  {
    std::lock_guard lock(mutex_);
    s = status_;
    f = faults_;
  }
  if (!s.streaming || !s.rs422 || f.refuse_connections || now <= stream_t0_) return;
  auto due = static_cast<std::uint64_t>(std::floor((now - stream_t0_) * s.scan_rate_hz));
  if (due <= stream_sent_) return;
  // A real sensor keeps its own clock and never bursts: frames this thread could not send in
  // time (a stalled reader, a full pty) are lost, not replayed at line speed, which would
  // crowd them into a fraction of their real duration on the receiver's timebase.
  if (due - stream_sent_ > std::max<std::uint64_t>(2, static_cast<std::uint64_t>(s.scan_rate_hz / 20))) stream_sent_ = due - 1;
  // The model's laser has fallen silent (its faults), or the rig host has not recorded its
  // first Delta Z yet (just started): this one sends nothing, frames due or not.
  if (rig_ && (rig_->displacement_silent(model_silence_s) || !rig_->displacement_at(0.0))) {
    stream_sent_ = due;
    return;
  }
  std::vector<std::uint8_t> out;
  std::string ascii;
  // The sensor reads the model's record a fixed lag behind (a real sensor's output lags its
  // measurement too): never past the record's end, where the newest sample would be held over.
  const double lag = rig_ ? rig_->record_lag_s() : 0.0;
  const bool same_rate = rig_ && std::abs(rig_->displacement_rate_hz() - s.scan_rate_hz) < 1e-6 * s.scan_rate_hz;
  const RigHost::Pick pick = same_rate ? RigHost::Pick::nearest : RigHost::Pick::interpolate;
  for (; stream_sent_ < due; ++stream_sent_) {
    // Sample time on our clock, mapped onto the rig host's timebase for the Delta Z lookup.
    double t = stream_t0_ + static_cast<double>(stream_sent_) / s.scan_rate_hz;
    std::uint16_t d = value_at(rig_ ? rig_->now_s() - (now - t) - lag : 0.0, pick);
    std::uint64_t k = stream_sent_ + 1;
    if (f.sensor_error_code > 0 && (f.sensor_error_every <= 0 || k % static_cast<std::uint64_t>(f.sensor_error_every) == 0))
      d = static_cast<std::uint16_t>(f.sensor_error_code);
    if (s.ascii) {
      ascii += o::encode_ascii_value(d);
    } else {
      auto b = o::encode_value(d);
      out.insert(out.end(), b.begin(), b.end());
    }
  }
  {
    std::lock_guard lock(mutex_);
    status_.values_sent = stream_sent_;
  }
  if (s.ascii) write_bytes(reinterpret_cast<const std::uint8_t*>(ascii.data()), ascii.size(), true);
  else write_bytes(out.data(), out.size(), true);
}

bool VirtualLaser::advance_boot(double now) {
  std::vector<std::string> lines;
  {
    std::lock_guard lock(mutex_);
    if (booting_until_ < 0.0) return false;
    const std::vector<std::string> text = {
        "\r\n", "MICRO-EPSILON optoNCDT\r\n", config_.model + " CI1402\r\n", "SoftVer: 1.001.796\r\n",
        "MR: " + std::to_string(static_cast<int>(config_.measuring_range_mm)) + "\r\n",
        "Scanrate: " + std::to_string(static_cast<int>(status_.scan_rate_hz)) + "Hz\r\n", "ready\r\n"};
    while (boot_lines_sent_ < text.size() && now >= next_boot_line_at_) {
      lines.push_back(text[boot_lines_sent_++]);
      next_boot_line_at_ += config_.boot_line_s;
    }
    if (lines.empty() && boot_lines_sent_ == text.size()) {
      // Booted with its saved settings: the data output is back on by itself.
      booting_until_ = -1.0;
      status_.streaming = status_.rs422;
      stream_t0_ = now;
      stream_sent_ = 0;
      return false;
    }
  }
  for (const auto& l : lines) write_bytes(reinterpret_cast<const std::uint8_t*>(l.data()), l.size(), false);
  return true;
}

void VirtualLaser::run() {
  o::CommandParser parser;
  std::uint8_t buf[256];
  while (running_) {
    pollfd p{master_, POLLIN, 0};
    ::poll(&p, 1, 2);
    const bool booting = advance_boot(own_now());
    ssize_t r = ::read(master_, buf, sizeof buf);
    bool silent = false;
    {
      std::lock_guard lock(mutex_);
      silent = faults_.refuse_connections;
    }
    for (ssize_t i = 0; i < r; ++i) {
      if (booting || silent) continue;  // rebooting or unplugged: input is lost
      if (auto c = parser.feed(buf[i])) handle(*c);
    }
    if (!booting) stream_due(own_now());
  }
}

}  // namespace rheovane::sim::instruments
