#pragma once
// The whole emulated rig on the wire: the virtual rig a scene asks for, hosted and paced at
// wall time, and its four virtual instruments on real OS transports (SCPI on loopback TCP,
// the laser on a pty, the encoder on the CAN datagram stand-in). Scene keys in [wire] set the
// emulated hardware (shaker gain, laser range, encoder resolution, ports), [faults.<name>]
// the injected faults. Used by rheovane-rig and by the daemon's wire emulation.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "rheovane/sim/instruments/rig_host.hpp"
#include "rheovane/sim/instruments/scpi_tcp_server.hpp"
#include "rheovane/sim/instruments/virtual_encoder.hpp"
#include "rheovane/sim/instruments/virtual_laser.hpp"
#include "rheovane/sim/instruments/virtual_scpi_instruments.hpp"
#include "rheovane/sim/scene.hpp"

namespace rheovane::sim::instruments {

// What a driver needs to know to talk to the emulated hardware (the "lab notebook").
struct WireSettings {
  // The table the drivers are configured with (typed in by hand, as on the lab PC), mm per Vpp.
  std::vector<ShakerGainPoint> shaker_gain{{1.0, 0.01}, {5000.0, 0.01}};
  // What the virtual shaker really does, when the scene gives it a transfer function
  // ([wire] shaker_resonance_hz, shaker_q, shaker_dc_mm_per_vpp, shaker_rolloff_hz): a dense
  // table of it. Empty: the shaker does exactly what shaker_gain says.
  std::vector<ShakerGainPoint> shaker_response;
  double laser_range_mm = 10.0;
  double laser_reference_mm = 5.0;
  double laser_sign = -1.0;
  double laser_scan_rate_hz = 1500.0;
  std::uint32_t encoder_units_per_rev = 8192;
  std::uint8_t encoder_node = 1;
  std::uint16_t shaker_port = 0, supply_port = 0, encoder_port = 0;  // 0: ephemeral
  std::string encoder_can_interface;  // "vcan0": the encoder on SocketCAN instead of the UDP stand-in
};
// The virtual shaker's transfer function: a second-order resonance (f_r, Q) over a first-order
// roll-off (f_c), g(f) = g0 / sqrt((1 - (f/f_r)^2)^2 + (f/(Q f_r))^2) / sqrt(1 + (f/f_c)^2), mm per Vpp.
double shaker_transfer_mm_per_vpp(double frequency_hz, double dc_mm_per_vpp, double resonance_hz, double q, double rolloff_hz);
// Reads [wire]; errors name the key.
WireSettings parse_wire_settings(const Scene& scene);

class VirtualInstrumentSet {
 public:
  // Takes the virtual rig (e.g. make_virtual_rig(scene)) and builds the instruments around it.
  VirtualInstrumentSet(const Scene& scene, std::unique_ptr<hal::Rig> rig);
  ~VirtualInstrumentSet();
  VirtualInstrumentSet(const VirtualInstrumentSet&) = delete;
  VirtualInstrumentSet& operator=(const VirtualInstrumentSet&) = delete;

  void start();
  void stop();
  // instrument name -> address: shaker, supply (tcp://), laser (serial:///dev/pts/N), encoder (canudp://).
  [[nodiscard]] std::map<std::string, std::string> endpoints() const;
  // One JSON line: {"scene":..., "rig":..., "endpoints":{...}}.
  [[nodiscard]] std::string endpoints_json() const;
  [[nodiscard]] const WireSettings& settings() const { return settings_; }

  RigHost& host() { return *host_; }
  VirtualFunctionGenerator& function_generator() { return *fg_; }
  VirtualDcSupply& supply() { return *psu_; }
  VirtualLaser& laser() { return *laser_; }
  VirtualEncoder& encoder() { return *encoder_; }
  ScpiTcpServer& shaker_server() { return *fg_server_; }
  ScpiTcpServer& supply_server() { return *psu_server_; }

 private:
  std::string scene_name_;
  WireSettings settings_;
  std::unique_ptr<RigHost> host_;
  std::unique_ptr<VirtualFunctionGenerator> fg_;
  std::unique_ptr<VirtualDcSupply> psu_;
  std::unique_ptr<ScpiTcpServer> fg_server_, psu_server_;
  std::unique_ptr<VirtualLaser> laser_;
  std::unique_ptr<VirtualEncoder> encoder_;
  bool started_ = false;
};

}  // namespace rheovane::sim::instruments
