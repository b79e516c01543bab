#include "rheovane/sim/instruments/virtual_encoder.hpp"

#include <arpa/inet.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <numbers>
#include <poll.h>
#include <stdexcept>
#include <sys/socket.h>
#include <unistd.h>

namespace rheovane::sim::instruments {

namespace co = protocols::canopen;
using Clock = std::chrono::steady_clock;

namespace {
std::uint32_t key(co::ObjectAddress a) { return (std::uint32_t{a.index} << 8) | a.sub; }
}  // namespace

co::ObjectAddress VirtualEncoder::abort_address(co::ObjectAddress asked) const {
  return config_.aborts_name_other_object ? co::ObjectAddress{0, 0} : asked;
}

VirtualEncoder::VirtualEncoder(RigHost* rig, VirtualEncoderConfig config, std::uint16_t port)
    : rig_(rig), config_(config) {
  if (!config_.can_interface.empty()) {
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0)
      throw std::runtime_error(std::string("virtual encoder: socket(PF_CAN): ") + std::strerror(errno) +
                               " (no CAN in this kernel: use the UDP stand-in)");
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, config_.can_interface.c_str(), IFNAMSIZ - 1);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    if (::ioctl(fd_, SIOCGIFINDEX, &ifr) != 0 ||
        (addr.can_ifindex = ifr.ifr_ifindex, ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)) {
      std::string why = std::strerror(errno);
      ::close(fd_);
      throw std::runtime_error("virtual encoder: cannot use CAN interface " + config_.can_interface + ": " + why);
    }
    defaults();
    return;
  }
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error(std::string("virtual encoder: socket: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    std::string why = std::strerror(errno);
    ::close(fd_);
    throw std::runtime_error("virtual encoder: cannot bind 127.0.0.1:" + std::to_string(port) + ": " + why);
  }
  socklen_t len = sizeof a;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
  defaults();
}

VirtualEncoder::~VirtualEncoder() {
  stop();
  if (fd_ >= 0) ::close(fd_);
}

void VirtualEncoder::defaults() {
  const std::uint8_t n = config_.node;
  od_.clear();
  od_[key({co::object::device_type, 0})] = (0x02u << 16) | co::profile_406;  // multi-turn
  od_[key({co::object::heartbeat_producer_ms, 0})] = config_.default_heartbeat_ms;
  od_[key({co::object::tpdo1_communication, 0})] = 5;
  od_[key({co::object::tpdo1_communication, 1})] = co::cob_id_no_rtr | (co::cob::tpdo1 + n);
  od_[key({co::object::tpdo1_communication, 2})] = co::transmission_event_manufacturer;
  od_[key({co::object::tpdo1_communication, 3})] = 0;
  od_[key({co::object::tpdo1_communication, 5})] = 0;  // no event timer until configured
  od_[key({co::object::tpdo1_mapping, 0})] = 1;
  od_[key({co::object::tpdo1_mapping, 1})] = co::mapping_entry(co::object::position, 0, 32);
  od_[key({co::object::operating_parameters, 0})] = config_.scaling_on ? co::operating_scaling_bit : 0;
  od_[key({co::object::units_per_revolution, 0})] = config_.scaled_units_per_revolution;
  od_[key({co::object::total_measuring_range, 0})] = config_.scaled_units_per_revolution * config_.revolutions;
  od_[key({co::object::singleturn_resolution, 0})] = config_.units_per_revolution;
  od_[key({co::object::number_of_revolutions, 0})] = config_.revolutions;
  od_[key({co::object::identity, 0})] = 4;
  od_[key({co::object::identity, 1})] = 0x52484556u;  // vendor id (virtual: "RHEV")
  od_[key({co::object::identity, 2})] = 406;                          // product code
  od_[key({co::object::identity, 3})] = 0x00010000u;                  // revision 1.0
  od_[key({co::object::identity, 4})] = 1;                            // serial number
  od_[key({co::object::preset, 0})] = config_.preset;
  od_[key({co::object::position, 0})] = 0;
  od_[key({co::object::cyclic_timer_ms, 0})] = config_.cyclic_timer_ms;
  last_sent_.reset();
  state_ = co::NmtState::pre_operational;
  boot_pending_ = true;
}

void VirtualEncoder::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { run(); });
}

void VirtualEncoder::stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

void VirtualEncoder::set_faults(const LinkFaults& f) {
  std::lock_guard lock(mutex_);
  faults_ = f;
  rng_.seed(f.seed);
}

void VirtualEncoder::reset_node() {
  std::lock_guard lock(mutex_);
  defaults();
}

co::NmtState VirtualEncoder::state() const {
  std::lock_guard lock(mutex_);
  return state_;
}

std::uint32_t VirtualEncoder::position_now() {
  double theta = 0.0;
  if (rig_) {
    if (auto a = rig_->angle_at(rig_->now_s())) theta = a->value;
  }
  std::uint64_t range;
  std::uint32_t units, preset;
  {
    std::lock_guard lock(mutex_);
    // Scaling off: physical steps (0x6501) and range (0x6501 x 0x6502); on: 0x6001 and 0x6002.
    const bool scaled = od_[key({co::object::operating_parameters, 0})] & co::operating_scaling_bit;
    units = od_[key({scaled ? co::object::units_per_revolution : co::object::singleturn_resolution, 0})];
    range = scaled ? od_[key({co::object::total_measuring_range, 0})]
                   : std::uint64_t{units} * od_[key({co::object::number_of_revolutions, 0})];
    preset = od_[key({co::object::preset, 0})];
  }
  if (range == 0) range = std::uint64_t{1} << 32;
  auto counts = static_cast<std::int64_t>(std::floor(theta / (2 * std::numbers::pi) * units)) + preset;
  auto r = static_cast<std::int64_t>(range);
  return static_cast<std::uint32_t>(((counts % r) + r) % r);
}

void VirtualEncoder::broadcast(const co::CanFrame& f, bool droppable) {
  std::vector<sockaddr_in> peers;
  {
    std::lock_guard lock(mutex_);
    if (faults_.heartbeat_lost) return;  // a silent node: nothing leaves it
    if (droppable && faults_.drop_probability > 0) {
      std::uniform_real_distribution<double> u(0.0, 1.0);
      if (u(rng_) < faults_.drop_probability) return;
    }
    peers = peers_;
  }
  auto w = co::to_wire(f);
  if (!config_.can_interface.empty()) {
    (void)::send(fd_, w.data(), w.size(), MSG_DONTWAIT);  // a real bus: everyone hears it
    return;
  }
  for (const auto& p : peers)
    ::sendto(fd_, w.data(), w.size(), MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&p), sizeof p);
}

std::optional<std::uint32_t> VirtualEncoder::od_read(co::ObjectAddress a, std::uint32_t& abort) {
  if (a.index == co::object::position && a.sub == 0) return position_now();
  std::lock_guard lock(mutex_);
  auto it = od_.find(key(a));
  if (it == od_.end()) {
    bool index_known = false;
    for (auto& [k, v] : od_) index_known |= (k >> 8) == a.index;
    abort = index_known ? co::sdo_abort::no_subindex : co::sdo_abort::no_object;
    return std::nullopt;
  }
  return it->second;
}

std::uint32_t VirtualEncoder::od_write(co::ObjectAddress a, std::uint32_t v, std::uint8_t) {
  std::lock_guard lock(mutex_);
  auto it = od_.find(key(a));
  if (it == od_.end()) return co::sdo_abort::no_object;
  switch (a.index) {
    case co::object::device_type:
    case co::object::position:
    case co::object::singleturn_resolution:
    case co::object::number_of_revolutions:
    case co::object::identity:
      return co::sdo_abort::read_only;
    case co::object::tpdo1_mapping: {
      // CiA 301: mapping may change only while the PDO is invalid, and only with count 0.
      bool invalid = od_[key({co::object::tpdo1_communication, 1})] & co::cob_id_invalid;
      if (!invalid) return co::sdo_abort::wrong_state;
      if (a.sub == 0 && v > 1) return co::sdo_abort::value_out_of_range;
      if (a.sub == 1 && od_[key({co::object::tpdo1_mapping, 0})] != 0) return co::sdo_abort::wrong_state;
      if (a.sub == 1 && (v >> 16) != co::object::position) return co::sdo_abort::not_mappable;
      break;
    }
    case co::object::tpdo1_communication:
      if (a.sub == 2 && !(v == 254 || v == 255 || (v >= 1 && v <= 240))) return co::sdo_abort::value_out_of_range;
      break;
    default:
      break;
  }
  it->second = v;
  return 0;
}

void VirtualEncoder::send_tpdo(bool only_on_change) {
  std::uint32_t pos = position_now();
  {
    std::lock_guard lock(mutex_);
    if (od_[key({co::object::tpdo1_communication, 1})] & co::cob_id_invalid) return;
    if (od_[key({co::object::tpdo1_mapping, 0})] == 0) return;
    if (only_on_change && last_sent_ == pos) return;
    last_sent_ = pos;
  }
  broadcast(co::make_position_tpdo(config_.node, pos));
  ++pdos_;
}

void VirtualEncoder::on_frame(const co::CanFrame& f) {
  const std::uint8_t n = config_.node;
  if (auto nmt = co::parse_nmt(f)) {
    if (nmt->node != 0 && nmt->node != n) return;
    std::lock_guard lock(mutex_);
    switch (nmt->command) {
      case co::NmtCommand::start:
        state_ = co::NmtState::operational;
        last_sent_.reset();
        break;
      case co::NmtCommand::stop: state_ = co::NmtState::stopped; break;
      case co::NmtCommand::pre_operational: state_ = co::NmtState::pre_operational; break;
      case co::NmtCommand::reset_node:
      case co::NmtCommand::reset_communication: defaults(); break;
    }
    return;
  }
  if (co::is_sync(f)) {
    std::uint32_t type;
    bool operational;
    {
      std::lock_guard lock(mutex_);
      type = od_[key({co::object::tpdo1_communication, 2})];
      operational = state_ == co::NmtState::operational;
    }
    if (operational && type >= 1 && type <= 240 && (++sync_count_ % type) == 0) send_tpdo();
    return;
  }
  if (auto req = co::parse_sdo_request(f, n)) {
    {
      std::lock_guard lock(mutex_);
      if (state_ == co::NmtState::stopped) return;  // SDO is off in "stopped"
    }
    std::uint32_t abort = 0;
    switch (req->kind) {
      case co::SdoRequest::Kind::upload: {
        auto v = od_read(req->address, abort);
        broadcast(v ? co::make_sdo_upload_response(n, req->address, *v, 4) : co::make_sdo_abort(n, abort_address(req->address), abort, true));
        break;
      }
      case co::SdoRequest::Kind::download:
        abort = od_write(req->address, req->value, req->size);
        broadcast(abort ? co::make_sdo_abort(n, abort_address(req->address), abort, true)
                        : co::make_sdo_download_response(n, req->address));
        break;
      case co::SdoRequest::Kind::abort: break;
      case co::SdoRequest::Kind::unsupported:
        broadcast(co::make_sdo_abort(n, req->address, co::sdo_abort::unknown_command, true));
        break;
    }
  }
}

void VirtualEncoder::run() {
  std::array<std::uint8_t, 64> buf{};
  while (running_) {
    pollfd p{fd_, POLLIN, 0};
    ::poll(&p, 1, 1);
    for (int guard = 0; guard < 64; ++guard) {
      sockaddr_in from{};
      socklen_t len = sizeof from;
      ssize_t r = ::recvfrom(fd_, buf.data(), buf.size(), MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from), &len);
      if (r < 0) break;
      {
        std::lock_guard lock(mutex_);
        bool known = false;
        for (const auto& q : peers_) known |= q.sin_port == from.sin_port && q.sin_addr.s_addr == from.sin_addr.s_addr;
        if (!known) peers_.push_back(from);
      }
      if (auto f = co::from_wire({buf.data(), static_cast<std::size_t>(r)})) on_frame(*f);
    }
    run_timers();
  }
}

void VirtualEncoder::run_timers() {
  auto now = Clock::now();
  std::uint32_t hb_ms, type, timer_ms;
  co::NmtState state;
  bool boot;
  {
    std::lock_guard lock(mutex_);
    hb_ms = od_[key({co::object::heartbeat_producer_ms, 0})];
    type = od_[key({co::object::tpdo1_communication, 2})];
    timer_ms = config_.tpdo_timer == TpdoTimer::cyclic_timer_6200 ? od_[key({co::object::cyclic_timer_ms, 0})]
                                                                  : od_[key({co::object::tpdo1_communication, 5})];
    if (config_.fixed_period_ms > 0) timer_ms = config_.fixed_period_ms;
    state = state_;
    boot = boot_pending_ && (!peers_.empty() || !config_.can_interface.empty());
    if (boot) boot_pending_ = false;
  }
  if (boot) broadcast(co::make_heartbeat(config_.node, co::NmtState::boot_up), false);
  if (hb_ms > 0 && now >= next_heartbeat_) {
    broadcast(co::make_heartbeat(config_.node, state), false);
    next_heartbeat_ = now + std::chrono::milliseconds(hb_ms);
  }
  if (state == co::NmtState::operational && (type == 254 || type == 255) && timer_ms > 0) {
    // Keep the timer's cadence when this thread wakes late (a loaded host): send the PDOs
    // that are due; after a long stall (> 50 ms) restart the schedule instead.
    if (now - next_pdo_ > std::chrono::milliseconds(50)) next_pdo_ = now;
    for (int k = 0; k < 25 && now >= next_pdo_; ++k) {
      send_tpdo(type == 254);
      next_pdo_ += std::chrono::milliseconds(timer_ms);
    }
  }
}

}  // namespace rheovane::sim::instruments
