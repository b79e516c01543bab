#include "rheovane/drivers/can_encoder.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <fmt/format.h>

#include "rheovane/drivers/driver_error.hpp"

namespace rheovane::drivers {

namespace co = protocols::canopen;

namespace {
std::string object_name(std::uint16_t index, std::uint8_t sub) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%04X:%02X", index, sub);
  return buf;
}
}  // namespace

CanEncoder::CanEncoder(CanEncoderConfig config, std::unique_ptr<CanTransport> bus, hal::Clock& clock)
    : config_(std::move(config)),
      bus_(std::move(bus)),
      clock_(clock),
      ring_(config_.buffer_capacity),
      backoff_(config_.backoff_initial, config_.backoff_max),
      gaps_(config_.event_timer_ms / 1000.0) {}

CanEncoder::~CanEncoder() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

std::string CanEncoder::endpoint() const { return bus_->endpoint() + "#node" + std::to_string(config_.node); }

double CanEncoder::resolution_rad() const { return units_ ? 2 * std::numbers::pi / units_ : 0.0; }

void CanEncoder::set_error(const std::string& e) {
  std::lock_guard lock(mutex_);
  last_error_ = e;
}

std::string CanEncoder::last_error() const {
  std::lock_guard lock(mutex_);
  return last_error_;
}

std::string CanEncoder::scaling() const {
  std::lock_guard lock(mutex_);
  return scaling_;
}

std::uint32_t CanEncoder::device_type() const {
  std::lock_guard lock(mutex_);
  return device_type_;
}

double CanEncoder::measured_rate_hz() const {
  std::lock_guard lock(mutex_);
  return measured_rate_hz_;
}

CanEncoder::Stats CanEncoder::stats() const {
  std::lock_guard lock(mutex_);
  Stats s = stats_;
  s.lost = ring_.lost() + stats_.missed;
  return s;
}

hal::Status CanEncoder::send(const co::CanFrame& f, const std::string& what) {
  hal::Status s = bus_->send(f, deadline_in(config_.sdo_timeout));
  if (s != hal::Status::ok) set_error(describe_failure(config_.name, endpoint(), what, bus_->last_error()));
  return s;
}

hal::Status CanEncoder::sdo_read(std::uint16_t index, std::uint8_t sub, std::uint32_t& value) {
  // One retry on a timeout: a lost frame on a busy bus should not fail the whole setup.
  hal::Status s = sdo_read_once(index, sub, value);
  return s == hal::Status::timeout ? sdo_read_once(index, sub, value) : s;
}

hal::Status CanEncoder::sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) {
  hal::Status s = sdo_write_once(index, sub, value, size);
  return s == hal::Status::timeout ? sdo_write_once(index, sub, value, size) : s;
}

hal::Status CanEncoder::sdo_read_once(std::uint16_t index, std::uint8_t sub, std::uint32_t& value) {
  return sdo_exchange(co::make_sdo_upload_request(config_.node, {index, sub}), co::ObjectAddress{index, sub},
                      co::SdoResponse::Kind::upload, "SDO read " + object_name(index, sub),
                      " (node id, bitrate, power?)", &value);
}

hal::Status CanEncoder::sdo_write_once(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) {
  return sdo_exchange(co::make_sdo_download_request(config_.node, {index, sub}, value, size), co::ObjectAddress{index, sub},
                      co::SdoResponse::Kind::download_ack,
                      "SDO write " + object_name(index, sub) + " = " + std::to_string(value), "", nullptr);
}

hal::Status CanEncoder::sdo_exchange(const co::CanFrame& request, co::ObjectAddress address,
                                     co::SdoResponse::Kind expected, const std::string& what,
                                     const std::string& timeout_hint, std::uint32_t* value) {
  if (hal::Status s = send(request, what); s != hal::Status::ok) return s;
  Deadline deadline = deadline_in(config_.sdo_timeout);
  for (;;) {
    co::CanFrame f;
    hal::Status s = bus_->receive(f, deadline);
    if (s != hal::Status::ok) {
      set_error(describe_failure(config_.name, endpoint(), what,
                                 s == hal::Status::timeout ? "no SDO response within " +
                                                                 std::to_string(config_.sdo_timeout.count()) + " ms" +
                                                                 timeout_hint
                                                           : bus_->last_error()));
      return s;
    }
    auto r = co::parse_sdo_response(f, config_.node);
    if (!r) {
      handle(f, clock_.now_s());  // heartbeats and PDOs keep flowing during SDO traffic
      continue;
    }
    if (r->kind == co::SdoResponse::Kind::abort) {
      // Only one request is outstanding, so an abort from this node answers it even when it
      // names another object (some devices put 0000:00 or the last object there).
      const std::string other = r->address == address ? "" : " (the abort names object " +
                                                                 object_name(r->address.index, r->address.sub) + ")";
      set_error(describe_failure(config_.name, endpoint(), what, "aborted: " + co::describe_abort(r->value) + other));
      return hal::Status::error;
    }
    if (!(r->address == address)) continue;
    if (r->kind != expected) {
      set_error(describe_failure(config_.name, endpoint(), what,
                                 expected == co::SdoResponse::Kind::upload
                                     ? "unexpected SDO response (segmented transfer?)"
                                     : "unexpected SDO response"));
      return hal::Status::error;
    }
    if (value) *value = r->value;
    return hal::Status::ok;
  }
}

hal::Outcome CanEncoder::setup() {
  operational_ = false;
  auto fail = [&](hal::Status s) { return hal::Outcome::failure(s, last_error()); };
  if (!bus_->is_open()) {
    hal::Outcome o = bus_->open();
    if (!o.ok()) {
      set_error(describe_failure(config_.name, endpoint(), "", "cannot open the bus: " + o.message));
      return fail(o.status);
    }
  }
  const std::uint8_t n = config_.node;
  if (hal::Status s = send(co::make_nmt(co::NmtCommand::pre_operational, n), "NMT pre-operational"); s != hal::Status::ok)
    return fail(s);
  std::uint32_t device_type = 0;
  if (hal::Status s = sdo_read(co::object::device_type, 0, device_type); s != hal::Status::ok) return fail(s);
  if ((device_type & 0xFFFF) != co::profile_406) {
    set_error(describe_failure(config_.name, endpoint(), "SDO read 1000:00",
                               fmt::format("device type 0x{:08X} is not a CiA 406 encoder", device_type)));
    return fail(hal::Status::error);
  }
  Resolution res;
  if (hal::Status s = read_resolution(res); s != hal::Status::ok) return fail(s);
  if (hal::Status s = configure_tpdo(); s != hal::Status::ok) return fail(s);
  {
    std::lock_guard lock(mutex_);
    device_type_ = device_type;
    scaling_ = res.note;
  }
  units_ = res.units;
  unwrap_ = co::PositionUnwrapper(res.wrap);
  gaps_.reset();  // a new stream: no gap across the setup
  if (hal::Status s = send(co::make_nmt(co::NmtCommand::start, n), "NMT start"); s != hal::Status::ok) return fail(s);
  operational_ = true;
  heartbeat_ok_ = true;
  last_heartbeat_ = clock_.now_s();
  if (hal::Status s = confirm_operational(); s != hal::Status::ok) return fail(s);
  if (hal::Status s = check_rate(); s != hal::Status::ok) return fail(s);
  link_status_ = static_cast<std::uint8_t>(hal::Status::ok);
  needs_setup_ = false;
  std::lock_guard lock(mutex_);
  ++stats_.setups;
  return hal::Outcome::success();
}

hal::Status CanEncoder::read_resolution(Resolution& r) {
  // 0x6000 bit 2 decides what the position counts (CiA 406): encoders ship with scaling off,
  // and then 0x6001/0x6002 are not applied; the physical 0x6501 (x 0x6502) is. This driver does
  // not switch scaling on (that changes the encoder's stored setup): it uses what is in force.
  std::uint32_t params = 0;
  const hal::Status params_read = sdo_read(co::object::operating_parameters, 0, params);
  if (params_read == hal::Status::timeout) return params_read;
  const bool scaled = params_read == hal::Status::ok && (params & co::operating_scaling_bit);
  std::uint32_t units = 0, range = 0;
  const std::uint16_t units_object = scaled ? co::object::units_per_revolution : co::object::singleturn_resolution;
  if (hal::Status s = sdo_read(units_object, 0, units); s != hal::Status::ok) return s;
  if (units == 0) {
    set_error(describe_failure(config_.name, endpoint(), fmt::format("SDO read {:04X}:00", units_object),
                               "the resolution per revolution is 0"));
    return hal::Status::error;
  }
  r.units = units;
  r.wrap = std::uint64_t{1} << 32;  // without a readable range the register wraps at 2^32
  if (scaled) {
    if (sdo_read(co::object::total_measuring_range, 0, range) == hal::Status::ok && range > 0) r.wrap = range;
    r.note = fmt::format("scaling on (6000:00 bit 2): {} units per revolution (6001:00), range {} (6002:00)", units,
                         r.wrap);
    return hal::Status::ok;
  }
  if (sdo_read(co::object::number_of_revolutions, 0, range) == hal::Status::ok && range > 0)
    r.wrap = std::uint64_t{units} * range;
  std::uint32_t configured = 0;
  const bool has_6001 = sdo_read(co::object::units_per_revolution, 0, configured) == hal::Status::ok;
  r.note = fmt::format("scaling off (6000:00 = 0x{:X}{}): physical resolution {} steps per revolution (6501:00), "
                       "range {}{}",
                       params, params_read == hal::Status::ok ? "" : ", unreadable", units, r.wrap,
                       has_6001 && configured != units ? fmt::format("; 6001:00 = {} is not applied", configured) : "");
  set_error("");  // the optional reads above may have left an abort message
  return hal::Status::ok;
}

hal::Status CanEncoder::configure_tpdo() {
  const std::uint32_t cob = co::cob::tpdo1 + config_.node;
  struct Step {
    std::uint16_t index;
    std::uint8_t sub;
    std::uint32_t value;
    std::uint8_t size;
  };
  // Type 255: cyclic on the timer as CiA 406 defines it; 254 leaves the trigger to the vendor.
  const Step steps[] = {
      {co::object::heartbeat_producer_ms, 0, config_.heartbeat_ms, 2},
      {co::object::tpdo1_communication, 1, co::cob_id_invalid | co::cob_id_no_rtr | cob, 4},
      {co::object::tpdo1_mapping, 0, 0, 1},
      {co::object::tpdo1_mapping, 1, co::mapping_entry(co::object::position, 0, 32), 4},
      {co::object::tpdo1_mapping, 0, 1, 1},
      {co::object::tpdo1_communication, 2, co::transmission_event_profile, 1},
      {co::object::tpdo1_communication, 5, config_.event_timer_ms, 2},
  };
  for (const Step& st : steps) {
    if (hal::Status s = sdo_write(st.index, st.sub, st.value, st.size); s != hal::Status::ok) return s;
  }
  // Some encoders take TPDO1's period from the cyclic timer 0x6200 and ignore 1800:05: write
  // both. An encoder without 0x6200 aborts, which is fine; the rate check below has the last word.
  if (hal::Status s = sdo_write(co::object::cyclic_timer_ms, 0, config_.event_timer_ms, 2); s == hal::Status::timeout)
    return s;
  return sdo_write(co::object::tpdo1_communication, 1, co::cob_id_no_rtr | cob, 4);
}

hal::Status CanEncoder::confirm_operational() {
  // NMT has no acknowledgement: wait for a heartbeat that says operational (or a TPDO). A
  // heartbeat sent just before the node saw the start command still says pre-operational.
  const std::uint8_t n = config_.node;
  Deadline confirm = deadline_in(std::max<Millis>(config_.sdo_timeout, Millis(3 * config_.heartbeat_ms + 20)));
  for (bool confirmed = false; !confirmed;) {
    co::CanFrame f;
    hal::Status s = bus_->receive(f, confirm);
    if (s != hal::Status::ok) {
      operational_ = false;
      set_error(describe_failure(config_.name, endpoint(), "NMT start",
                                 "node did not report operational (no heartbeat 05 or TPDO1)"));
      return s;
    }
    auto st = co::parse_heartbeat(f, n);
    if (st && *st != co::NmtState::operational) continue;
    confirmed = st.has_value() || co::parse_position_tpdo(f, n).has_value();
    handle(f, clock_.now_s() - bus_->last_receive_age_s());
  }
  return hal::Status::ok;
}

hal::Status CanEncoder::check_rate() {
  // The configured period is only a request: measure what arrives and refuse a rate far from
  // it (an encoder that keeps its own timer, or sends only when the position changes).
  const double period_s = config_.event_timer_ms / 1000.0;
  const auto window = std::clamp(Millis(static_cast<long>(40 * config_.event_timer_ms)), config_.rate_window_min, Millis(2000));
  const Deadline end = deadline_in(window);
  std::uint64_t frames = 0;
  double first = 0.0, last = 0.0;
  for (;;) {
    co::CanFrame f;
    hal::Status s = bus_->receive(f, end);
    if (s == hal::Status::timeout) break;
    if (s != hal::Status::ok) {
      set_error(describe_failure(config_.name, endpoint(), "TPDO1 rate check", "bus lost: " + bus_->last_error()));
      return s;
    }
    const double t = clock_.now_s() - bus_->last_receive_age_s();
    if (co::parse_position_tpdo(f, config_.node)) {
      if (frames++ == 0) first = t;
      last = t;
    }
    handle(f, t);
  }
  const double configured = 1.0 / period_s;
  double measured = frames >= 2 && last > first ? static_cast<double>(frames - 1) / (last - first) : 0.0;
  if (frames < 2) measured = static_cast<double>(frames) / std::chrono::duration<double>(window).count();
  {
    std::lock_guard lock(mutex_);
    measured_rate_hz_ = measured;
  }
  if (measured >= configured / config_.rate_tolerance_factor && measured <= configured * config_.rate_tolerance_factor)
    return hal::Status::ok;
  operational_ = false;
  set_error(describe_failure(
      config_.name, endpoint(), "TPDO1 rate check",
      fmt::format("TPDO1 arrives at {:.1f} Hz ({} frames in {} ms), configured {:.1f} Hz (1800:05 = 6200:00 = {} ms, "
                  "type 255): the encoder keeps a timer of its own or sends only on a change; set its TPDO1 period "
                  "as its manual says",
                  measured, frames, window.count(), configured, config_.event_timer_ms)));
  return hal::Status::error;
}

hal::Outcome CanEncoder::init() {
  if (thread_.joinable()) {
    running_ = false;
    thread_.join();
  }
  hal::Outcome o = setup();
  if (!o.ok()) return o;
  running_ = true;
  thread_ = std::thread([this] { reader(); });
  return o;
}

void CanEncoder::flag(double now, const std::string& why, hal::Status s) {
  ring_.push({now, std::nan(""), false});
  link_status_ = static_cast<std::uint8_t>(s);
  std::lock_guard lock(mutex_);
  ++stats_.flagged;
  last_error_ = why;
}

void CanEncoder::handle(const co::CanFrame& f, double now) {
  const std::uint8_t n = config_.node;
  if (auto pos = co::parse_position_tpdo(f, n)) {
    if (!operational_) return;
    std::int64_t counts = unwrap_.update(*pos);
    double theta = config_.direction * 2 * std::numbers::pi * static_cast<double>(counts) / units_;
    // Frames missing from the event timer's grid are reported on the next sample, as lost,
    // never filled in (the point's count says how many the window lacks).
    const std::uint32_t missed = gaps_.on_frame(now);
    ring_.push({now, theta, heartbeat_ok_.load(), missed});
    std::lock_guard lock(mutex_);
    ++stats_.pdos;
    stats_.missed += missed;
    return;
  }
  if (auto st = co::parse_heartbeat(f, n)) {
    last_heartbeat_ = now;
    {
      std::lock_guard lock(mutex_);
      ++stats_.heartbeats;
    }
    if (!heartbeat_ok_) {
      heartbeat_ok_ = true;
      link_status_ = static_cast<std::uint8_t>(hal::Status::ok);
    }
    if (*st != co::NmtState::operational && operational_) {
      // The node rebooted or was switched by someone else: set it up again.
      flag(now, describe_failure(config_.name, endpoint(), "", "node reports " + co::to_string(*st) +
                                                                  " instead of operational; re-running setup"),
           hal::Status::not_connected);
      operational_ = false;
      needs_setup_ = true;
    }
    return;
  }
  if (auto e = co::parse_emcy(f, n)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "EMCY 0x%04X, error register 0x%02X", e->code, e->error_register);
    std::lock_guard lock(mutex_);
    ++stats_.emcy;
    if (e->code != 0) last_error_ = describe_failure(config_.name, endpoint(), "", buf);
  }
}

void CanEncoder::reader() {
  const double hb_timeout = config_.heartbeat_timeout_factor * config_.heartbeat_ms / 1000.0;
  while (running_) {
    if (needs_setup_ || !bus_->is_open()) {
      if (!backoff_.ready()) {
        std::this_thread::sleep_for(Millis(5));
        continue;
      }
      hal::Outcome o = setup();
      if (o.ok()) {
        backoff_.succeeded();
      } else {
        needs_setup_ = true;
        backoff_.failed();
      }
      continue;
    }
    co::CanFrame f;
    hal::Status s = bus_->receive(f, deadline_in(Millis(10)));
    double now = clock_.now_s();
    if (s == hal::Status::ok) {
      handle(f, now - bus_->last_receive_age_s());  // stamped when the kernel took the frame in
    } else if (s != hal::Status::timeout) {
      flag(now, describe_failure(config_.name, endpoint(), "", "bus lost: " + bus_->last_error()), hal::Status::not_connected);
      bus_->close();
      needs_setup_ = true;
      continue;
    }
    if (heartbeat_ok_ && now - last_heartbeat_ > hb_timeout) {
      heartbeat_ok_ = false;
      flag(now, describe_failure(config_.name, endpoint(), "",
                                 "heartbeat lost: none for " + std::to_string(static_cast<int>(hb_timeout * 1000)) +
                                     " ms (cable, power, bus-off?); angles flagged until it returns"),
           hal::Status::not_connected);
    }
  }
}

hal::ReadResult CanEncoder::read(std::span<hal::Sample> out) {
  hal::ReadResult r;
  std::uint64_t lost = 0;
  r.count = static_cast<std::uint32_t>(ring_.drain(out, r.more, lost));
  // Samples the ring overwrote (a reader that did not drain) are lost too: on the first one out.
  if (lost > 0 && r.count > 0) out[0].lost_before += static_cast<std::uint32_t>(lost);
  hal::Status s = static_cast<hal::Status>(link_status_.load());
  if (!running_) s = hal::Status::not_connected;
  if (lost > 0 && s == hal::Status::ok) s = hal::Status::error;
  r.status_code = static_cast<std::uint8_t>(s);
  return r;
}

hal::Outcome CanEncoder::safe_off() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
  operational_ = false;
  if (!bus_->is_open()) return hal::Outcome::success();
  hal::Status s = send(co::make_nmt(co::NmtCommand::pre_operational, config_.node), "NMT pre-operational");
  return s == hal::Status::ok ? hal::Outcome::success() : hal::Outcome::failure(s, last_error());
}

}  // namespace rheovane::drivers
