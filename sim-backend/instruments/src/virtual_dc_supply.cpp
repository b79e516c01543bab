#include <algorithm>
#include <cctype>

#include "rheovane/sim/instruments/virtual_scpi_instruments.hpp"

namespace rheovane::sim::instruments {

namespace scpi = protocols::scpi;

namespace {
// "CH2" -> 2; 0 when the text is not a channel name.
int parse_channel_name(const std::string& p) {
  if (p.size() == 3 && std::toupper(static_cast<unsigned char>(p[0])) == 'C' &&
      std::toupper(static_cast<unsigned char>(p[1])) == 'H' && p[2] >= '1' && p[2] <= '3')
    return p[2] - '0';
  return 0;
}
// "(@2)" -> 2 (a Keysight channel list of one); 0 otherwise.
int parse_channel_list(const std::string& p) {
  if (p.size() == 4 && p[0] == '(' && p[1] == '@' && p[2] >= '1' && p[2] <= '3' && p[3] == ')') return p[2] - '0';
  return 0;
}
}  // namespace

VirtualDcSupply::VirtualDcSupply(RigHost* rig, int motor_channel, scpi::Identity id)
    : ScpiDevice(std::move(id)), rig_(rig), motor_channel_(motor_channel) {
  reset();
}

VirtualDcSupply::VirtualDcSupply(RigHost* rig, SupplyModel model, InrushModel inrush, int motor_channel)
    : ScpiDevice(model == SupplyModel::keysight_e36312a
                     ? scpi::Identity{"Keysight Technologies", "E36312A", "MY00000000", "1.0.4-1.0.2-1.0.0"}
                     : scpi::Identity{"RIGOL TECHNOLOGIES", "DP832", "DP8C000000000", "00.01.14"}),
      rig_(rig),
      motor_channel_(motor_channel),
      model_(model),
      inrush_(inrush) {
  reset();
}

void VirtualDcSupply::reset() {
  std::lock_guard lock(mutex_);
  for (auto& c : ch_) c = Channel{};
  ch_[2].max_v = 5.0;
  ch_[2].ovp_v = 5.5;
  if (model_ == SupplyModel::keysight_e36312a) {
    // 6 V / 5 A on output 1, 25 V / 1 A on 2 and 3; its OVP has no off switch [U].
    ch_[0].max_v = 6.0, ch_[0].max_a = 5.0;
    ch_[1].max_v = ch_[2].max_v = 25.0;
    ch_[1].max_a = ch_[2].max_a = 1.0;
    for (auto& c : ch_) c.current_a = c.max_a, c.ovp_v = c.max_v * 1.1, c.ovp_on = true;
  }
  selected_ = 1;
}

double VirtualDcSupply::own_now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - origin_).count();
}

VirtualDcSupply::Channel VirtualDcSupply::channel(int n) const {
  std::lock_guard lock(mutex_);
  return ch_[std::clamp(n, 1, 3) - 1];
}

VirtualDcSupply::Channel& VirtualDcSupply::at(int ch) { return ch_[ch - 1]; }

int VirtualDcSupply::resolve_channel(int suffix, const scpi::Command& c, std::size_t i) const {
  if (suffix > 3) throw ScpiExecError(-114, "Header suffix out of range");
  if (suffix >= 1) return suffix;
  for (const auto& p : c.params)
    if (int n = parse_channel_list(p)) return n;
  if (c.params.size() > i) {
    if (int n = parse_channel_name(c.params[i])) return n;
  }
  return selected_;
}

void VirtualDcSupply::apply_to_rig(int ch) {
  if (!rig_ || ch != motor_channel_) return;
  Channel c = channel(ch);
  rig_->with_rig([&](hal::Rig& rig) {
    (void)rig.motor().set_current_limit(c.current_a);
    (void)rig.motor().set_voltage(c.voltage_v);
    (void)rig.motor().set_output(c.output);
    return 0;
  });
}

void VirtualDcSupply::update_protection(int n) {
  double running = 0.0;
  if (rig_ && n == motor_channel_ && channel(n).output) {
    hal::MotorReadback r;
    if (rig_->with_rig([&](hal::Rig& rig) { return rig.motor().measure(r); }) == hal::Status::ok) running = r.current_a;
  }
  bool tripped = false;
  {
    std::lock_guard lock(mutex_);
    Channel& ch = at(n);
    if (!ch.output) return;
    const double now = own_now();
    const double peak = running * inrush_.factor;
    if (ch.on_since < 0.0) {  // first look since the output went on: the inrush starts now
      ch.on_since = now;
      if (peak > ch.current_a) ch.cc_since = now, ch.cc_known_until = now + inrush_.inrush_s;
    }
    const bool inrush = now - ch.on_since < inrush_.inrush_s;
    if (model_ == SupplyModel::rigol_dp832) {
      // Constant current holds the output at the limit; the OCP compares what flows with its level.
      const double flowing = std::min(inrush ? std::max(peak, running) : running, ch.current_a);
      tripped = ch.ocp_on && flowing > ch.ocp_a;
    } else {
      // The OCP trips once the output has been in constant current longer than the delay. Commands
      // are the only times this model looks, so an inrush is counted for its whole length.
      if (running > ch.current_a) {
        if (ch.cc_since < 0.0) ch.cc_since = now;
        ch.cc_known_until = std::max(ch.cc_known_until, now);
      }
      tripped = ch.ocp_on && ch.cc_since >= 0.0 && std::min(now, ch.cc_known_until) - ch.cc_since > ch.ocp_delay_s;
      if (!tripped && ch.cc_since >= 0.0 && now > ch.cc_known_until) ch.cc_since = -1.0;  // the CC episode is over
    }
    if (tripped) ch.output = false, ch.tripped = true;
  }
  if (tripped) apply_to_rig(n);
}

// The settings and queries that read or change one channel's state (under the lock); false
// when the header is not one of them.
bool VirtualDcSupply::setting(const scpi::Command& c, std::string& reply, int& touched) {
  int suffix = 0;
  auto level = [&](double& field, double lo, double hi) {
    if (c.query) reply = scpi::format_number(field);
    else field = number_param(c, 0, lo, hi);
  };
  auto on_off = [&](bool on) { return model_ == SupplyModel::keysight_e36312a ? (on ? "1" : "0") : (on ? "ON" : "OFF"); };
  if (scpi::header_matches("[SOURce#]:VOLTage:PROTection[:LEVel]", c.header, &suffix)) {
    int n = resolve_channel(suffix, c, 99);
    level(at(n).ovp_v, 0.01, at(n).max_v * 1.1);
  } else if (scpi::header_matches("[SOURce#]:VOLTage:PROTection:STATe", c.header, &suffix)) {
    int n = resolve_channel(suffix, c, 99);
    if (c.query) reply = on_off(at(n).ovp_on);
    else at(n).ovp_on = bool_param(c, 0);
  } else if (scpi::header_matches("[SOURce#]:CURRent:PROTection[:LEVel]", c.header, &suffix)) {
    // The E36312A has no OCP level: its OCP is the CURR setting itself.
    if (model_ == SupplyModel::keysight_e36312a) return false;
    int n = resolve_channel(suffix, c, 99);
    level(at(n).ocp_a, 0.001, at(n).max_a * 1.1);
  } else if (scpi::header_matches("[SOURce#]:CURRent:PROTection:DELay", c.header, &suffix)) {
    if (model_ != SupplyModel::keysight_e36312a) return false;
    int n = resolve_channel(suffix, c, 99);
    level(at(n).ocp_delay_s, 0.0, 0.255);
  } else if (scpi::header_matches("[SOURce#]:CURRent:PROTection:STATe", c.header, &suffix)) {
    int n = resolve_channel(suffix, c, 99);
    if (c.query) reply = on_off(at(n).ocp_on);
    else at(n).ocp_on = bool_param(c, 0);
  } else if (scpi::header_matches("[SOURce#]:VOLTage[:LEVel][:IMMediate][:AMPLitude]", c.header, &suffix)) {
    int n = resolve_channel(suffix, c, 99);
    level(at(n).voltage_v, 0.0, at(n).max_v);
    touched = n;
  } else if (scpi::header_matches("[SOURce#]:CURRent[:LEVel][:IMMediate][:AMPLitude]", c.header, &suffix)) {
    int n = resolve_channel(suffix, c, 99);
    level(at(n).current_a, 0.0, at(n).max_a);
    touched = n;
  } else if (scpi::header_matches("OUTPut[:STATe]", c.header)) {
    int n = resolve_channel(0, c, 0);
    if (c.query) {
      reply = on_off(at(n).output);
    } else {
      std::size_t vi = (!c.params.empty() && parse_channel_name(c.params[0])) ? 1 : 0;
      const bool was = at(n).output;
      at(n).output = bool_param(c, vi);
      if (at(n).output) at(n).tripped = false;
      if (!at(n).output || !was) at(n).on_since = -1.0, at(n).cc_since = -1.0;  // a new switch-on, a new inrush
      touched = n;
    }
  } else {
    return false;
  }
  return true;
}

bool VirtualDcSupply::execute(const scpi::Command& c, std::string& reply) {
  int touched = 0;
  int tripped = 0;
  update_protection(motor_channel_);  // a delay that ran out since the last command trips first
  {
    std::lock_guard lock(mutex_);
    if (setting(c, reply, touched)) {
    } else if (scpi::header_matches("INSTrument:NSELect", c.header)) {
      if (c.query) reply = std::to_string(selected_);
      else selected_ = static_cast<int>(number_param(c, 0, 1, 3));
    } else if (scpi::header_matches("INSTrument[:SELect]", c.header)) {
      if (c.query) {
        reply = "CH" + std::to_string(selected_);
      } else {
        int n = c.params.empty() ? 0 : parse_channel_name(c.params[0]);
        if (!n) throw ScpiExecError(-224, "Illegal parameter value");
        selected_ = n;
      }
    } else if (scpi::header_matches("APPLy", c.header) && !c.query) {
      int n = c.params.empty() ? 0 : parse_channel_name(c.params[0]);
      if (!n) throw ScpiExecError(-224, "Illegal parameter value");
      if (c.params.size() > 1) at(n).voltage_v = number_param(c, 1, 0.0, at(n).max_v);
      if (c.params.size() > 2) at(n).current_a = number_param(c, 2, 0.0, at(n).max_a);
      touched = n;
    } else if (scpi::header_matches("MEASure:CURRent[:DC]", c.header) && c.query) {
      touched = -resolve_channel(0, c, 0);  // measured below, outside the lock
    } else if (scpi::header_matches("MEASure[:VOLTage][:DC]", c.header) && c.query) {
      touched = -10 - resolve_channel(0, c, 0);
    } else {
      return false;
    }
    // OVP: a voltage setting above the armed level trips the output off.
    for (int n = 1; n <= 3; ++n) {
      Channel& ch = at(n);
      if (ch.output && ch.ovp_on && ch.voltage_v > ch.ovp_v) {
        ch.output = false;
        ch.tripped = true;
        tripped = n;
      }
    }
  }
  if (touched > 0) apply_to_rig(touched);
  if (tripped > 0 && tripped != touched) apply_to_rig(tripped);
  if (touched > 0) update_protection(touched);  // a switch-on starts its inrush now
  if (touched < 0) {
    bool voltage = touched <= -10;
    int n = voltage ? -touched - 10 : -touched;
    Channel ch = channel(n);
    double value = 0.0;
    if (ch.output) {
      value = voltage ? ch.voltage_v : 0.0;
      if (n == motor_channel_ && rig_) {
        hal::MotorReadback r;
        if (rig_->with_rig([&](hal::Rig& rig) { return rig.motor().measure(r); }) == hal::Status::ok)
          value = voltage ? r.voltage_v : r.current_a;
      }
    }
    reply = scpi::format_number(value);
  }
  return true;
}

}  // namespace rheovane::sim::instruments
