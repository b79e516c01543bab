#pragma once
// Virtual CiA 406 encoder node on the CAN datagram stand-in: a loopback UDP "bus" carrying
// 16-byte struct can_frame records. Every peer that has sent a frame receives what the node
// sends (a two-member bus). Implements NMT, heartbeat producer (0x1017), SDO expedited
// access to its object dictionary, TPDO1 on its timer (type 255), on a change of position
// (type 254, this vendor's manufacturer-specific choice) or on SYNC (types 1..240), positions
// from the rig's theta. It ships as encoders do: scaling off (0x6000 bit 2 clear: the position
// counts 0x6501 physical steps per revolution, whatever 0x6001 says) and its own TPDO1 period
// in the cyclic timer 0x6200, which (by default) sets the period while 0x1800:05 is stored but
// not used. On vcan/can (config.can_interface) the same node serves a real SocketCAN bus.
// Faults: lost heartbeat (silent node), dropped frames, node reset, SDO aborts that name
// another object.
#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <netinet/in.h>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "rheovane/protocols/canopen.hpp"
#include "rheovane/sim/instruments/faults.hpp"
#include "rheovane/sim/instruments/rig_host.hpp"

namespace rheovane::sim::instruments {

// Which object sets TPDO1's period: encoders differ (docs/DRIVERS.md, encoder).
enum class TpdoTimer { cyclic_timer_6200, event_timer_1800 };

struct VirtualEncoderConfig {
  std::uint8_t node = 1;
  std::uint32_t units_per_revolution = 8192;  // 0x6501 physical single-turn resolution (13 bit)
  std::uint32_t revolutions = 4096;           // 0x6502, 12-bit multi turn: physical range 2^25
  std::uint32_t scaled_units_per_revolution = 3600;  // 0x6001 as shipped (used only with scaling on)
  bool scaling_on = false;                    // 0x6000 bit 2 at power-on
  std::uint16_t cyclic_timer_ms = 10;         // 0x6200 at power-on: 100 Hz of its own
  TpdoTimer tpdo_timer = TpdoTimer::cyclic_timer_6200;
  std::uint16_t fixed_period_ms = 0;          // non-zero: a firmware period no object changes
  bool aborts_name_other_object = false;      // fault: SDO aborts carry object 0000:00
  std::uint16_t default_heartbeat_ms = 0;     // 0x1017 at power-on (0: no heartbeat until set)
  std::uint32_t preset = 0;                   // position at theta = 0 (0x6003)
  // Non-empty: serve on this SocketCAN interface (e.g. "vcan0") instead of the UDP stand-in.
  // Throws where the kernel has no CAN (EAFNOSUPPORT) or the interface is missing.
  std::string can_interface;
};

class VirtualEncoder {
 public:
  VirtualEncoder(RigHost* rig, VirtualEncoderConfig config = {}, std::uint16_t port = 0);
  ~VirtualEncoder();
  VirtualEncoder(const VirtualEncoder&) = delete;
  VirtualEncoder& operator=(const VirtualEncoder&) = delete;

  void start();
  void stop();
  [[nodiscard]] std::uint16_t port() const { return port_; }
  [[nodiscard]] std::string address() const {
    return config_.can_interface.empty() ? "canudp://127.0.0.1:" + std::to_string(port_) : "can://" + config_.can_interface;
  }
  void set_faults(const LinkFaults& f);
  // A power cycle: object dictionary back to defaults, boot-up message, pre-operational.
  void reset_node();

  [[nodiscard]] protocols::canopen::NmtState state() const;
  [[nodiscard]] std::uint64_t pdos_sent() const { return pdos_; }
  // Raw position register the node would send now.
  std::uint32_t position_now();

 private:
  void run();
  void on_frame(const protocols::canopen::CanFrame& f);
  void broadcast(const protocols::canopen::CanFrame& f, bool droppable = true);
  void defaults();
  std::optional<std::uint32_t> od_read(protocols::canopen::ObjectAddress a, std::uint32_t& abort);
  std::uint32_t od_write(protocols::canopen::ObjectAddress a, std::uint32_t v, std::uint8_t size);
  void send_tpdo(bool only_on_change = false);
  void run_timers();
  [[nodiscard]] protocols::canopen::ObjectAddress abort_address(protocols::canopen::ObjectAddress asked) const;

  RigHost* rig_;
  VirtualEncoderConfig config_;
  int fd_ = -1;
  std::uint16_t port_ = 0;
  std::atomic<bool> running_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<sockaddr_in> peers_;
  LinkFaults faults_;
  std::mt19937_64 rng_{1};
  protocols::canopen::NmtState state_ = protocols::canopen::NmtState::pre_operational;
  std::map<std::uint32_t, std::uint32_t> od_;  // (index<<8|sub) -> value
  std::chrono::steady_clock::time_point next_heartbeat_{}, next_pdo_{};
  std::uint32_t sync_count_ = 0;
  std::optional<std::uint32_t> last_sent_;  // type 254: only a changed position goes out
  bool boot_pending_ = true;
  std::atomic<std::uint64_t> pdos_{0};
};

}  // namespace rheovane::sim::instruments
