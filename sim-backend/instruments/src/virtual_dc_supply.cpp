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
}  // namespace

VirtualDcSupply::VirtualDcSupply(RigHost* rig, int motor_channel, scpi::Identity id)
    : ScpiDevice(std::move(id)), rig_(rig), motor_channel_(motor_channel) {
  reset();
}

void VirtualDcSupply::reset() {
  std::lock_guard lock(mutex_);
  for (auto& c : ch_) c = Channel{};
  ch_[2].max_v = 5.0;
  ch_[2].ovp_v = 5.5;
  selected_ = 1;
}

VirtualDcSupply::Channel VirtualDcSupply::channel(int n) const {
  std::lock_guard lock(mutex_);
  return ch_[std::clamp(n, 1, 3) - 1];
}

VirtualDcSupply::Channel& VirtualDcSupply::at(int ch) { return ch_[ch - 1]; }

int VirtualDcSupply::resolve_channel(int suffix, const scpi::Command& c, std::size_t i) const {
  if (suffix > 3) throw ScpiExecError(-114, "Header suffix out of range");
  if (suffix >= 1) return suffix;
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

bool VirtualDcSupply::execute(const scpi::Command& c, std::string& reply) {
  int suffix = 0;
  int touched = 0;
  int tripped = 0;
  {
    std::lock_guard lock(mutex_);
    auto level = [&](double& field, double lo, double hi) {
      if (c.query) {
        reply = scpi::format_number(field);
      } else {
        field = number_param(c, 0, lo, hi);
      }
    };
    if (scpi::header_matches("[SOURce#]:VOLTage:PROTection[:LEVel]", c.header, &suffix)) {
      int n = resolve_channel(suffix, c, 99);
      level(at(n).ovp_v, 0.01, at(n).max_v * 1.1);
    } else if (scpi::header_matches("[SOURce#]:VOLTage:PROTection:STATe", c.header, &suffix)) {
      int n = resolve_channel(suffix, c, 99);
      if (c.query) reply = at(n).ovp_on ? "ON" : "OFF";
      else at(n).ovp_on = bool_param(c, 0);
    } else if (scpi::header_matches("[SOURce#]:CURRent:PROTection[:LEVel]", c.header, &suffix)) {
      int n = resolve_channel(suffix, c, 99);
      level(at(n).ocp_a, 0.001, at(n).max_a * 1.1);
    } else if (scpi::header_matches("[SOURce#]:CURRent:PROTection:STATe", c.header, &suffix)) {
      int n = resolve_channel(suffix, c, 99);
      if (c.query) reply = at(n).ocp_on ? "ON" : "OFF";
      else at(n).ocp_on = bool_param(c, 0);
    } else if (scpi::header_matches("[SOURce#]:VOLTage[:LEVel][:IMMediate][:AMPLitude]", c.header, &suffix)) {
      int n = resolve_channel(suffix, c, 99);
      level(at(n).voltage_v, 0.0, at(n).max_v);
      touched = n;
    } else if (scpi::header_matches("[SOURce#]:CURRent[:LEVel][:IMMediate][:AMPLitude]", c.header, &suffix)) {
      int n = resolve_channel(suffix, c, 99);
      level(at(n).current_a, 0.0, at(n).max_a);
      touched = n;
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
    } else if (scpi::header_matches("OUTPut[:STATe]", c.header)) {
      int n = resolve_channel(0, c, 0);
      if (c.query) {
        reply = at(n).output ? "ON" : "OFF";
      } else {
        std::size_t vi = (!c.params.empty() && parse_channel_name(c.params[0])) ? 1 : 0;
        at(n).output = bool_param(c, vi);
        if (at(n).output) at(n).tripped = false;
        touched = n;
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
    // Protection: a setting above the armed OVP/OCP level trips the output off.
    for (int n = 1; n <= 3; ++n) {
      Channel& ch = at(n);
      if (ch.output && ((ch.ovp_on && ch.voltage_v > ch.ovp_v) || (ch.ocp_on && ch.current_a > ch.ocp_a))) {
        ch.output = false;
        ch.tripped = true;
        tripped = n;
      }
    }
  }
  if (touched > 0) apply_to_rig(touched);
  if (tripped > 0 && tripped != touched) apply_to_rig(tripped);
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
