#include "rheovane/drivers/dc_supply.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "rheovane/drivers/driver_error.hpp"

namespace rheovane::drivers {

namespace scpi = protocols::scpi;

const std::vector<SupplyDialect>& supply_dialects() {
  // Rigol: Qcodes DP8xx; Keysight E36312A: public drivers (channel lists) and the E36300
  // programming guide (CURR:PROT:DEL 0..0.255 s); Aim-TTi: MX180T manual p.36, setters [U].
  // See docs/DRIVERS.md.
  static const std::vector<SupplyDialect> table = {
      {"rigol-dp832", "DP83", ":SOUR{ch}:VOLT {v}", ":SOUR{ch}:CURR {v}", ":SOUR{ch}:VOLT:PROT {v}",
       ":SOUR{ch}:VOLT:PROT:STAT ON", ":SOUR{ch}:CURR:PROT {v}", ":SOUR{ch}:CURR:PROT:STAT ON", ":OUTP CH{ch},ON",
       ":OUTP CH{ch},OFF", ":OUTP? CH{ch}", ":MEAS:VOLT? CH{ch}", ":MEAS:CURR? CH{ch}", "", "", true, true,
       OcpKind::level, "", 0.0},
      {"keysight-e36312a", "E363", "VOLT {v},(@{ch})", "CURR {v},(@{ch})", "VOLT:PROT {v},(@{ch})", "",
       "", "CURR:PROT:STAT ON,(@{ch})", "OUTP ON,(@{ch})", "OUTP OFF,(@{ch})", "OUTP? (@{ch})",
       "MEAS:VOLT? (@{ch})", "MEAS:CURR? (@{ch})", "", "", true, true, OcpKind::at_current_limit,
       "CURR:PROT:DEL {v},(@{ch})", 0.255},
      {"aimtti-mx", "MX", "V{ch} {v}", "I{ch} {v}", "OVP{ch} {v}", "", "OCP{ch} {v}", "", "OP{ch} 1", "OP{ch} 0",
       "OP{ch}?", "V{ch}O?", "I{ch}O?", "V", "A", false, false, OcpKind::level, "", 0.0},
  };
  return table;
}

const SupplyDialect& supply_dialect(const std::string& name) {
  std::string known;
  for (const auto& d : supply_dialects()) {
    if (d.name == name) return d;
    known += (known.empty() ? "" : ", ") + d.name;
  }
  throw std::invalid_argument("unknown supply dialect '" + name + "' (known: " + known + ")");
}

std::string expand_template(const std::string& tmpl, int channel, const std::string& value) {
  std::string out;
  for (std::size_t i = 0; i < tmpl.size(); ++i) {
    if (tmpl.compare(i, 4, "{ch}") == 0) {
      out += std::to_string(channel);
      i += 3;
    } else if (tmpl.compare(i, 3, "{v}") == 0) {
      out += value;
      i += 2;
    } else {
      out += tmpl[i];
    }
  }
  return out;
}

DcSupply::DcSupply(DcSupplyConfig config, std::unique_ptr<ScpiLink> link)
    : config_(std::move(config)),
      dialect_(supply_dialect(config_.dialect)),
      session_(config_.name, std::move(link), config_.timing, dialect_.has_error_queue) {
  if (config_.channel < 1 || config_.channel > 9) throw std::invalid_argument(config_.name + ": channel must be 1..9");
  if (!dialect_.set_ocp_delay.empty() && !(config_.ocp_delay_s >= 0.0 && config_.ocp_delay_s <= dialect_.max_ocp_delay_s))
    throw std::invalid_argument(fmt::format("{}: ocp_delay_s {:g} is outside 0..{:g} s, what the {} takes; its OCP trips "
                                            "when the output has been at the current limit that long",
                                            config_.name, config_.ocp_delay_s, dialect_.max_ocp_delay_s, dialect_.name));
}

hal::Status DcSupply::remember(hal::Status s) {
  if (s != hal::Status::ok) {
    last_error_ = session_.last_error();
    detail_ = session_.last_detail();
  }
  return s;
}

hal::Status DcSupply::refuse(hal::Status s, const std::string& what) {
  last_error_ = describe_failure(config_.name, session_.endpoint(), "", what);
  detail_ = what;
  return s;
}

hal::Outcome DcSupply::outcome(hal::Status s, std::string_view asked) {
  if (s == hal::Status::ok) return hal::Outcome::success();
  last_error_ = fmt::format("{} at {}: {}: {}", config_.name, session_.endpoint(), asked, detail_);
  return hal::Outcome::failure(s, last_error_);
}

hal::Outcome DcSupply::set_voltage(double volts) {
  const hal::Status s = apply_voltage(volts);
  return s == hal::Status::ok ? hal::Outcome::success() : outcome(s, fmt::format("set voltage {:g} V", volts));
}

hal::Outcome DcSupply::set_current_limit(double amps) {
  const hal::Status s = apply_current_limit(amps);
  return s == hal::Status::ok ? hal::Outcome::success() : outcome(s, fmt::format("set current limit {:g} A", amps));
}

hal::Outcome DcSupply::set_output(bool on) {
  return outcome(switch_output(on), on ? "switch the output on" : "switch the output off");
}

hal::Outcome DcSupply::measure(hal::MotorReadback& out) { return outcome(read_measurement(out), "measure"); }

hal::Status DcSupply::run(const std::string& tmpl, const std::string& value) {
  return remember(session_.command(expand_template(tmpl, config_.channel, value)));
}

hal::Outcome DcSupply::init() {
  std::string idn;
  if (hal::Status s = remember(session_.query("*IDN?", idn)); s != hal::Status::ok)
    return hal::Outcome::failure(s, last_error_);
  auto id = scpi::parse_idn(idn);
  if (!id || (!dialect_.idn_model.empty() && id->model.find(dialect_.idn_model) == std::string::npos)) {
    refuse(hal::Status::error, "*IDN? says '" + idn + "', expected a model containing '" + dialect_.idn_model +
                                   "' for dialect " + dialect_.name + "; fix the config");
    return hal::Outcome::failure(hal::Status::error, last_error_);
  }
  if (dialect_.clear_status) {
    if (hal::Status s = remember(session_.command("*CLS")); s != hal::Status::ok)
      return hal::Outcome::failure(s, last_error_);
  }
  if (hal::Status s = run(dialect_.output_off); s != hal::Status::ok) return hal::Outcome::failure(s, last_error_);
  if (hal::Status s = arm_protection(); s != hal::Status::ok) return hal::Outcome::failure(s, last_error_);
  return hal::Outcome::success();
}

// OVP first; then the current limit (the last one set, or ocp_a), so that no OCP is ever armed
// against a limit above it; then the OCP as the model has it: its own level at ocp_a, or (the
// E36312A, whose OCP is the limit itself) the time in constant current it may last, longer than
// the motor's inrush.
hal::Status DcSupply::arm_protection() {
  const std::string limit = scpi::format_number(limit_a_.value_or(config_.ocp_a));
  const bool level = dialect_.ocp_kind == OcpKind::level;
  for (auto [tmpl, v] : {std::pair{dialect_.set_ovp, scpi::format_number(config_.ovp_v)},
                         std::pair{dialect_.enable_ovp, std::string()}, std::pair{dialect_.set_current, limit},
                         std::pair{level ? dialect_.set_ocp : dialect_.set_ocp_delay,
                                   scpi::format_number(level ? config_.ocp_a : config_.ocp_delay_s)},
                         std::pair{dialect_.enable_ocp, std::string()}}) {
    if (tmpl.empty()) continue;
    if (hal::Status s = run(tmpl, v); s != hal::Status::ok) return s;
  }
  armed_at_reconnects_ = session_.reconnects();
  return hal::Status::ok;
}

hal::Status DcSupply::ensure_armed() {
  // After a reconnect the supply may have been power-cycled, with OVP/OCP off: arm them again
  // before any setting that could drive the motor (the output is left as it is).
  if (hal::Status s = session_.ensure_connected(); s != hal::Status::ok) return remember(s);
  return session_.reconnects() == armed_at_reconnects_ ? hal::Status::ok : arm_protection();
}

hal::Status DcSupply::apply_voltage(double volts) {
  if (!std::isfinite(volts) || volts < 0.0 || volts > config_.max_voltage_v || volts >= config_.ovp_v)
    return refuse(hal::Status::out_of_range,
                  fmt::format("refused, outside 0..{:g} V (software limit max_voltage_v {:g} V; OVP {:g} V, "
                              "which the setpoint must stay below)",
                              std::min(config_.max_voltage_v, config_.ovp_v), config_.max_voltage_v,
                              config_.ovp_v));
  if (hal::Status s = ensure_armed(); s != hal::Status::ok) return s;
  return run(dialect_.set_voltage, scpi::format_number(volts));
}

hal::Status DcSupply::apply_current_limit(double amps) {
  if (!std::isfinite(amps) || amps < 0.0 || amps > config_.ocp_a)
    return refuse(hal::Status::out_of_range,
                  fmt::format("refused, outside 0..{:g} A (the OCP armed at init)", config_.ocp_a));
  if (hal::Status s = ensure_armed(); s != hal::Status::ok) return s;
  hal::Status s = run(dialect_.set_current, scpi::format_number(amps));
  if (s == hal::Status::ok) limit_a_ = amps;
  return s;
}

hal::Status DcSupply::switch_output(bool on) {
  if (on) {
    if (hal::Status s = ensure_armed(); s != hal::Status::ok) return s;
  }
  return run(on ? dialect_.output_on : dialect_.output_off);
}

hal::Status DcSupply::query_state(bool& on) {
  std::string cmd = expand_template(dialect_.output_query, config_.channel);
  std::string reply;
  if (hal::Status s = session_.query(cmd, reply); s != hal::Status::ok) return remember(s);
  auto b = scpi::parse_bool(reply);
  if (!b) return refuse(hal::Status::error, fmt::format("{} reply '{}' is not ON/OFF", cmd, reply));
  on = *b;
  return hal::Status::ok;
}

hal::Status DcSupply::read_measurement(hal::MotorReadback& out) {
  double v = 0.0, i = 0.0;
  bool on = false;
  if (hal::Status s = session_.query_number(expand_template(dialect_.measure_voltage, config_.channel), v,
                                            dialect_.voltage_unit);
      s != hal::Status::ok)
    return remember(s);
  if (hal::Status s = session_.query_number(expand_template(dialect_.measure_current, config_.channel), i,
                                            dialect_.current_unit);
      s != hal::Status::ok)
    return remember(s);
  if (hal::Status s = query_state(on); s != hal::Status::ok) return s;
  out = {v, i, on};
  return hal::Status::ok;
}

hal::Outcome DcSupply::safe_off() {
  std::string report;
  for (int attempt = 0; attempt < 2; ++attempt) {
    bool on = true;
    hal::Status s = switch_output(false);
    if (s == hal::Status::ok) s = query_state(on);
    if (s == hal::Status::ok && !on) return hal::Outcome::success();
    report = s != hal::Status::ok ? last_error_
                                  : describe_failure(config_.name, session_.endpoint(), dialect_.output_query,
                                                     "output still reads ON");
    session_.disconnect();
    session_.reset_backoff();
  }
  last_error_ = "safe_off could not confirm the motor supply is off: " + report + "; switch it off by hand";
  return hal::Outcome::failure(hal::Status::error, last_error_);
}

}  // namespace rheovane::drivers
