#pragma once
// Device models of the two SCPI instruments: a Keysight 33500B-class function generator
// driving the emulated amplifier + shaker, and a Rigol DP832 supplying the vane motor. Their
// setpoints are applied to the virtual rig through the RigHost.
#include <chrono>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "rheovane/sim/instruments/rig_host.hpp"
#include "rheovane/sim/instruments/scpi_device.hpp"

namespace rheovane::sim::instruments {

// The emulated amplifier + shaker gain: plate amplitude per generator Vpp at a high-impedance
// input, by frequency (linear interpolation, held constant beyond the ends).
struct ShakerGainPoint {
  double frequency_hz;
  double mm_per_vpp;
};
double interpolate_gain(const std::vector<ShakerGainPoint>& table, double frequency_hz);

class VirtualFunctionGenerator final : public ScpiDevice {
 public:
  VirtualFunctionGenerator(RigHost* rig, std::vector<ShakerGainPoint> gain,
                           protocols::scpi::Identity id = {"Agilent Technologies", "33522B", "MY00000000",
                                                           "4.00-1.19-2.00-58-00"});

  struct State {
    std::string function = "SIN";
    double frequency_hz = 1000.0;
    double amplitude = 0.1;  // in `unit`, as displayed for the load setting
    std::string unit = "VPP";
    double offset_v = 0.0;
    double load_ohm = 50.0;  // 33500B power-on default; 9.9e37 means INF (high Z)
    bool output = false;
  };
  State state() const;
  // Voltage actually present at a high-impedance input (what the amplifier sees).
  double open_circuit_vpp() const;
  // Every command this instrument executed, oldest first ("SOUR1:FREQ 100", "OUTP1:LOAD?"),
  // the last 512: lets a test check the order a driver sends them in.
  std::vector<std::string> command_log() const;
  void clear_command_log();

 protected:
  bool execute(const protocols::scpi::Command& c, std::string& reply) override;
  void reset() override;

 private:
  void apply_to_rig();
  void record(const protocols::scpi::Command& c);
  void set_load(double load_ohm);
  // The frequency the rig's shaker really runs at while the output drives it (a generator whose
  // output drifts from its setting, from the model's faults); empty when off or unknown.
  std::optional<double> driven_frequency_hz();

  RigHost* rig_;
  std::vector<ShakerGainPoint> gain_;
  mutable std::mutex mutex_;
  State s_;
  static constexpr std::size_t max_log = 512;
  std::deque<std::string> log_;
};

// Which supply the model answers as: the DP832's separate OCP level, which trips at once when
// the output current exceeds it; or the E36312A's OCP, which has no level of its own and trips
// when the output has been in constant current (at the CURR setting) for longer than its delay.
enum class SupplyModel { rigol_dp832, keysight_e36312a };

// The motor as a load at switch-on: for `inrush_s` it draws `factor` times its running current
// (what the rig measures), clamped by the supply's current limit.
struct InrushModel {
  double factor = 4.0;
  double inrush_s = 0.03;
};

class VirtualDcSupply final : public ScpiDevice {
 public:
  explicit VirtualDcSupply(RigHost* rig, int motor_channel = 1,
                           protocols::scpi::Identity id = {"RIGOL TECHNOLOGIES", "DP832", "DP8C000000000",
                                                           "00.01.14"});
  VirtualDcSupply(RigHost* rig, SupplyModel model, InrushModel inrush = {}, int motor_channel = 1);
  struct Channel {
    double voltage_v = 0.0;
    double current_a = 3.0;  // the limit it powers up with: the full rating [U]
    double ovp_v = 33.0, ocp_a = 3.3;
    double ocp_delay_s = 0.0;  // E36312A: time in constant current before the OCP trips [U: power-on value]
    bool ovp_on = false, ocp_on = false, output = false, tripped = false;
    double max_v = 30.0, max_a = 3.0;
    double on_since = -1.0;    // own time the output went on (the inrush starts)
    double cc_since = -1.0;    // own time the output went into constant current, -1: not in CC
    double cc_known_until = -1.0;  // the CC episode lasts at least until then (an inrush's end)
  };
  Channel channel(int n) const;

 protected:
  bool execute(const protocols::scpi::Command& c, std::string& reply) override;
  void reset() override;

 private:
  int resolve_channel(int suffix, const protocols::scpi::Command& c, std::size_t param_index) const;
  bool setting(const protocols::scpi::Command& c, std::string& reply, int& touched);
  void apply_to_rig(int ch);
  // The OCP against the load's current now (the inrush after switch-on, then the rig's).
  void update_protection(int ch);
  double own_now() const;
  Channel& at(int ch);

  RigHost* rig_;
  int motor_channel_;
  SupplyModel model_ = SupplyModel::rigol_dp832;
  InrushModel inrush_;
  std::chrono::steady_clock::time_point origin_ = std::chrono::steady_clock::now();
  mutable std::mutex mutex_;
  Channel ch_[3];
  int selected_ = 1;
};

}  // namespace rheovane::sim::instruments
