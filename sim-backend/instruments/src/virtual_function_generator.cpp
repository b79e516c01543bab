#include <algorithm>
#include <cctype>
#include <cmath>

#include "rheovane/sim/instruments/virtual_scpi_instruments.hpp"

namespace rheovane::sim::instruments {

namespace scpi = protocols::scpi;

namespace {
constexpr double high_z = 9.9e37;  // what the 33500B reports for OUTP:LOAD INF
constexpr double max_hz = 20e6;
constexpr double min_hz = 1e-6;
constexpr double max_vpp_hiz = 20.0;
constexpr double min_vpp_hiz = 0.002;

std::string function_short(const std::string& p) {
  for (const char* f : {"SINusoid", "SQUare", "RAMP", "PULSe", "NOISe", "DC", "TRIangle", "PRBS", "ARB"}) {
    if (scpi::is_keyword(p, f)) {
      std::string s;
      for (const char* c = f; *c; ++c)
        if (std::isupper(static_cast<unsigned char>(*c))) s += *c;
      return s;
    }
  }
  throw ScpiExecError(-224, "Illegal parameter value");
}
}  // namespace

double interpolate_gain(const std::vector<ShakerGainPoint>& t, double f) {
  if (t.empty()) return 0.0;
  if (f <= t.front().frequency_hz) return t.front().mm_per_vpp;
  if (f >= t.back().frequency_hz) return t.back().mm_per_vpp;
  std::size_t hi = 1;
  while (t[hi].frequency_hz < f) ++hi;
  double w = (f - t[hi - 1].frequency_hz) / (t[hi].frequency_hz - t[hi - 1].frequency_hz);
  return t[hi - 1].mm_per_vpp + w * (t[hi].mm_per_vpp - t[hi - 1].mm_per_vpp);
}

VirtualFunctionGenerator::VirtualFunctionGenerator(RigHost* rig, std::vector<ShakerGainPoint> gain,
                                                   scpi::Identity id)
    : ScpiDevice(std::move(id)), rig_(rig), gain_(std::move(gain)) {}

VirtualFunctionGenerator::State VirtualFunctionGenerator::state() const {
  std::lock_guard lock(mutex_);
  return s_;
}

namespace {
// Open-circuit voltage per displayed volt for a load setting: the 50-ohm source into the load
// the setting assumes (33500 manual: a 50-ohm setting into an open input gives twice the voltage).
double open_per_displayed(double load_ohm) { return load_ohm >= 1e30 ? 1.0 : (load_ohm + 50.0) / load_ohm; }
}  // namespace

double VirtualFunctionGenerator::open_circuit_vpp() const {
  std::lock_guard lock(mutex_);
  double vpp = s_.unit == "VRMS" ? s_.amplitude * 2.0 * std::sqrt(2.0) : s_.amplitude;
  return vpp * open_per_displayed(s_.load_ohm);
}

std::vector<std::string> VirtualFunctionGenerator::command_log() const {
  std::lock_guard lock(mutex_);
  return {log_.begin(), log_.end()};
}

void VirtualFunctionGenerator::clear_command_log() {
  std::lock_guard lock(mutex_);
  log_.clear();
}

void VirtualFunctionGenerator::record(const scpi::Command& c) {
  std::string entry = c.header + (c.query ? "?" : "");
  for (std::size_t i = 0; i < c.params.size(); ++i) entry += (i == 0 ? " " : ",") + c.params[i];
  log_.push_back(std::move(entry));
  if (log_.size() > max_log) log_.pop_front();
}

void VirtualFunctionGenerator::set_load(double load_ohm) {
  // As the real one: a new load setting keeps the voltage at the connector and rescales what
  // is displayed and queried (amplitude and offset), so APPL? still agrees with the last VOLT
  // sent for the new setting while the amplifier sees what the last VOLT meant before it.
  const double k = open_per_displayed(s_.load_ohm) / open_per_displayed(load_ohm);
  s_.amplitude *= k;
  s_.offset_v *= k;
  s_.load_ohm = load_ohm;
}

void VirtualFunctionGenerator::reset() {
  {
    std::lock_guard lock(mutex_);
    s_ = State{};
  }
  apply_to_rig();
}

void VirtualFunctionGenerator::apply_to_rig() {
  if (!rig_) return;
  State s = state();
  double vpp = open_circuit_vpp();
  double amplitude_m = interpolate_gain(gain_, s.frequency_hz) * vpp * 1e-3;
  rig_->with_rig([&](hal::Rig& rig) {
    if (s.output && s.function == "SIN")
      (void)rig.shaker().set_sine(s.frequency_hz, amplitude_m);
    else
      (void)rig.shaker().off();
    return 0;
  });
}

std::optional<double> VirtualFunctionGenerator::driven_frequency_hz() {
  const State s = state();
  if (!rig_ || !s.output || s.function != "SIN") return std::nullopt;
  hal::ShakerReadback r;
  const hal::Status st = rig_->with_rig([&](hal::Rig& rig) { return rig.shaker().readback(r).status; });
  if (st != hal::Status::ok || !r.output_on) return std::nullopt;
  return r.frequency_hz;
}

bool VirtualFunctionGenerator::execute(const scpi::Command& c, std::string& reply) {
  int suffix = 0;
  // Queried before the lock: the instrument reports what it really puts out, as a drifting
  // oscillator would, so that the driver's readback check can see it.
  const std::optional<double> driven_hz = c.query ? driven_frequency_hz() : std::nullopt;
  auto channel_ok = [&] {
    if (suffix > 1) throw ScpiExecError(-114, "Header suffix out of range");  // one channel modelled
  };
  bool changed = false;
  {
    std::lock_guard lock(mutex_);
    record(c);
    if (scpi::header_matches("[SOURce#]:FREQuency[:CW]", c.header, &suffix)) {
      channel_ok();
      if (c.query) {
        reply = scpi::format_nr3(driven_hz.value_or(s_.frequency_hz));
      } else {
        s_.frequency_hz = number_param(c, 0, min_hz, max_hz);
        changed = true;
      }
    } else if (scpi::header_matches("[SOURce#]:VOLTage:UNIT", c.header, &suffix)) {
      channel_ok();
      if (c.query) {
        reply = s_.unit;
      } else {
        if (c.params.empty()) throw ScpiExecError(-109, "Missing parameter");
        // A new unit converts the displayed value; the output stays as it is (sine: Vpp = 2 sqrt 2 Vrms).
        const double vpp_per_vrms = 2.0 * std::sqrt(2.0);
        if (scpi::is_keyword(c.params[0], "VPP")) {
          if (s_.unit == "VRMS") s_.amplitude *= vpp_per_vrms;
          s_.unit = "VPP";
        } else if (scpi::is_keyword(c.params[0], "VRMS")) {
          if (s_.unit == "VPP") s_.amplitude /= vpp_per_vrms;
          s_.unit = "VRMS";
        }
        else if (scpi::is_keyword(c.params[0], "DBM")) throw ScpiExecError(-221, "Settings conflict;dBm not valid with high Z");
        else throw ScpiExecError(-224, "Illegal parameter value");
      }
    } else if (scpi::header_matches("[SOURce#]:VOLTage:OFFSet", c.header, &suffix)) {
      channel_ok();
      if (c.query) reply = scpi::format_nr3(s_.offset_v);
      else s_.offset_v = number_param(c, 0, -10.0, 10.0), changed = true;
    } else if (scpi::header_matches("[SOURce#]:VOLTage[:LEVel][:IMMediate][:AMPLitude]", c.header, &suffix)) {
      channel_ok();
      if (c.query) {
        reply = scpi::format_nr3(s_.amplitude);
      } else {
        double scale = s_.load_ohm >= 1e30 ? 1.0 : s_.load_ohm / (s_.load_ohm + 50.0);
        double max_v = max_vpp_hiz * scale / (s_.unit == "VRMS" ? 2.0 * std::sqrt(2.0) : 1.0);
        double min_v = min_vpp_hiz * scale / (s_.unit == "VRMS" ? 2.0 * std::sqrt(2.0) : 1.0);
        if (c.params.empty()) throw ScpiExecError(-109, "Missing parameter");
        auto v = scpi::is_keyword(c.params[0], "MAXimum") ? std::optional<double>(max_v)
                 : scpi::is_keyword(c.params[0], "MINimum") ? std::optional<double>(min_v)
                                                            : scpi::parse_number(c.params[0]);
        if (!v) throw ScpiExecError(-104, "Data type error");
        if (*v > max_v || *v < min_v) {
          // The 33500B clips to the limit and says so.
          s_.amplitude = std::clamp(*v, min_v, max_v);
          changed = true;
          push_error(-222, *v > max_v ? "Data out of range;value clipped to upper limit"
                                      : "Data out of range;value clipped to lower limit");
        } else {
          s_.amplitude = *v;
          changed = true;
        }
      }
    } else if (scpi::header_matches("[SOURce#]:FUNCtion[:SHAPe]", c.header, &suffix)) {
      channel_ok();
      if (c.query) reply = s_.function;
      else s_.function = function_short(c.params.empty() ? "" : c.params[0]), changed = true;
    } else if (scpi::header_matches("[SOURce#]:APPLy", c.header, &suffix) && c.query) {
      channel_ok();
      reply = scpi::format_apply({s_.function, driven_hz.value_or(s_.frequency_hz), s_.amplitude, s_.offset_v});
    } else if (scpi::header_matches("[SOURce#]:APPLy:SINusoid", c.header, &suffix) && !c.query) {
      channel_ok();
      s_.function = "SIN";
      if (c.params.size() > 0) s_.frequency_hz = number_param(c, 0, min_hz, max_hz);
      if (c.params.size() > 1) s_.amplitude = number_param(c, 1, min_vpp_hiz / 2, max_vpp_hiz);
      if (c.params.size() > 2) s_.offset_v = number_param(c, 2, -10.0, 10.0);
      s_.output = true;  // APPLy turns the output on
      changed = true;
    } else if (scpi::header_matches("OUTPut#:LOAD", c.header, &suffix)) {
      channel_ok();
      if (c.query) {
        reply = scpi::format_nr3(s_.load_ohm >= 1e30 ? high_z : s_.load_ohm);
      } else {
        if (c.params.empty()) throw ScpiExecError(-109, "Missing parameter");
        set_load(scpi::is_keyword(c.params[0], "INFinity") ? high_z : number_param(c, 0, 1.0, 10e3));
      }
    } else if (scpi::header_matches("OUTPut#[:STATe]", c.header, &suffix)) {
      channel_ok();
      if (c.query) reply = s_.output ? "1" : "0";
      else s_.output = bool_param(c, 0), changed = true;
    } else {
      return false;
    }
  }
  if (changed) apply_to_rig();
  return true;
}

}  // namespace rheovane::sim::instruments
