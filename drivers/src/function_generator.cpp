#include "rheovane/drivers/function_generator.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "rheovane/drivers/driver_error.hpp"

namespace rheovane::drivers {

namespace scpi = protocols::scpi;

namespace {
constexpr double high_z_ohm = 1e37;          // OUTP:LOAD? reads 9.9E+37 for INF
constexpr double offset_tolerance_v = 1e-6;  // the offset is set to 0; APPL? reports it in volts
}  // namespace

const std::vector<FunctionGeneratorDialect>& function_generator_dialects() {
  static const std::vector<FunctionGeneratorDialect> table = {
      {"keysight-33500b", "335", ":SOUR1", ":OUTP1", 20.0},
      {"keysight-33220a", "33220A", "", ":OUTP", 20.0},
  };
  return table;
}

const FunctionGeneratorDialect& function_generator_dialect(const std::string& name) {
  std::string known;
  for (const auto& d : function_generator_dialects()) {
    if (d.name == name) return d;
    known += (known.empty() ? "" : ", ") + d.name;
  }
  throw std::invalid_argument("unknown function generator dialect '" + name + "' (known: " + known + ")");
}

FunctionGenerator::FunctionGenerator(FunctionGeneratorConfig config, std::unique_ptr<ScpiLink> link)
    : config_(std::move(config)),
      dialect_(function_generator_dialect(config_.dialect)),
      session_(config_.name, std::move(link), config_.timing, true) {
  if (config_.calibration.empty())
    throw std::invalid_argument(config_.name + ": no shaker calibration table; add [[shaker.calibration]] rows");
}

hal::Status FunctionGenerator::remember(hal::Status s) {
  if (s != hal::Status::ok) {
    last_error_ = session_.last_error();
    detail_ = session_.last_detail();
  }
  return s;
}

hal::Status FunctionGenerator::refuse(hal::Status s, const std::string& what) {
  last_error_ = describe_failure(config_.name, session_.endpoint(), "", what);
  detail_ = what;
  return s;
}

hal::Outcome FunctionGenerator::outcome(hal::Status s, std::string_view asked) {
  if (s == hal::Status::ok) return hal::Outcome::success();
  last_error_ = fmt::format("{} at {}: {}: {}", config_.name, session_.endpoint(), asked, detail_);
  return hal::Outcome::failure(s, last_error_);
}

hal::Outcome FunctionGenerator::set_sine(double frequency_hz, double amplitude_m) {
  const hal::Status s = apply_sine(frequency_hz, amplitude_m);
  if (s == hal::Status::ok) return hal::Outcome::success();
  return outcome(s, fmt::format("set sine {:g} Hz, {:g} mm", frequency_hz, amplitude_m * 1e3));
}

hal::Outcome FunctionGenerator::off() { return outcome(switch_off(), "switch the output off"); }

hal::Outcome FunctionGenerator::readback(hal::ShakerReadback& out) { return outcome(read_state(out), "read back"); }

hal::Status FunctionGenerator::configure_output() {
  const std::string& src = dialect_.source;
  for (const std::string& cmd : {dialect_.output + ":LOAD INF", src + ":FUNC SIN", src + ":VOLT:UNIT VPP",
                                 src + ":VOLT:OFFS 0", dialect_.output + " OFF"}) {
    if (hal::Status s = session_.command(cmd); s != hal::Status::ok) return remember(s);
  }
  output_on_ = false;
  configured_at_reconnects_ = session_.reconnects();
  return hal::Status::ok;
}

hal::Outcome FunctionGenerator::init() {
  std::string idn;
  if (hal::Status s = remember(session_.query("*IDN?", idn)); s != hal::Status::ok)
    return hal::Outcome::failure(s, last_error_);
  auto id = scpi::parse_idn(idn);
  if (!id) {
    refuse(hal::Status::error, "*IDN? reply '" + idn + "' is not 'maker,model,serial,firmware'");
    return hal::Outcome::failure(hal::Status::error, last_error_);
  }
  if (!dialect_.idn_model.empty() && id->model.find(dialect_.idn_model) == std::string::npos) {
    refuse(hal::Status::error, "instrument is '" + id->manufacturer + " " + id->model + "', expected a model containing '" +
                                   dialect_.idn_model + "' for dialect " + dialect_.name + "; fix the config");
    return hal::Outcome::failure(hal::Status::error, last_error_);
  }
  identity_ = *id;
  if (hal::Status s = session_.command("*CLS"); s != hal::Status::ok)
    return hal::Outcome::failure(remember(s), last_error_);
  if (hal::Status s = configure_output(); s != hal::Status::ok) return hal::Outcome::failure(s, last_error_);
  return hal::Outcome::success();
}

hal::Status FunctionGenerator::apply_sine(double frequency_hz, double amplitude_m) {
  if (!std::isfinite(frequency_hz) || !std::isfinite(amplitude_m) || amplitude_m < 0.0)
    return refuse(hal::Status::out_of_range,
                  "refused, the frequency and amplitude must be finite and the amplitude >= 0");
  if (amplitude_m == 0.0) return switch_off();
  auto vpp = config_.calibration.vpp_for(frequency_hz, amplitude_m * 1e3);
  if (!vpp)
    return refuse(hal::Status::out_of_range,
                  fmt::format("no calibration at {:g} Hz (table covers {:g}-{:g} Hz); add a [[shaker.calibration]] "
                              "row or sweep inside the table",
                              frequency_hz, config_.calibration.min_hz(), config_.calibration.max_hz()));
  double limit = std::min(config_.max_vpp, dialect_.max_vpp_hiz);
  if (*vpp > limit)
    return refuse(hal::Status::out_of_range,
                  fmt::format("A = {:g} mm at {:g} Hz needs {:.4g} Vpp, above the limit {:g} Vpp (max_vpp {:g}, "
                              "the generator's {:g} into high impedance)",
                              amplitude_m * 1e3, frequency_hz, *vpp, limit, config_.max_vpp, dialect_.max_vpp_hiz));
  // After a reconnect the generator may have been power-cycled (LOAD back to 50 ohm would
  // double the plate amplitude): configure it again before any setpoint. Connect first, so a
  // reconnect that this very call makes is seen.
  if (hal::Status s = session_.ensure_connected(); s != hal::Status::ok) return remember(s);
  if (session_.reconnects() != configured_at_reconnects_) {
    if (hal::Status s = configure_output(); s != hal::Status::ok) return s;
  }
  // The load first, before any setting: a VOLT sent at a 50-ohm setting doubles the voltage at
  // the amplifier's input, and APPL? would still agree with it.
  if (hal::Status s = check_load(); s != hal::Status::ok) return s;
  const std::string& src = dialect_.source;
  if (hal::Status s = session_.command(src + ":FREQ " + scpi::format_number(frequency_hz)); s != hal::Status::ok)
    return remember(s);
  if (hal::Status s = session_.command(src + ":VOLT " + scpi::format_number(*vpp)); s != hal::Status::ok)
    return remember(s);
  // Everything read back before the output goes on, never after: a mismatch leaves it off.
  if (hal::Status s = verify_setpoint(frequency_hz, *vpp); s != hal::Status::ok) return s;
  // Always sent (idempotent): a cached "already on" could be wrong after a front-panel change.
  if (hal::Status s = session_.command(dialect_.output + " ON"); s != hal::Status::ok) return remember(s);
  output_on_ = true;
  return hal::Status::ok;
}

// The readback that must pass before OUTP ON: the load again (it may change between the two
// reads), the unit, then APPL? (function, frequency, amplitude, offset).
hal::Status FunctionGenerator::verify_setpoint(double frequency_hz, double vpp) {
  if (hal::Status s = check_load(); s != hal::Status::ok) return s;
  std::string unit;
  if (hal::Status s = session_.query(dialect_.source + ":VOLT:UNIT?", unit); s != hal::Status::ok)
    return fail_off(remember(s));
  if (!scpi::is_keyword(unit, "VPP"))
    return fail_off(refuse(hal::Status::error,
                           fmt::format("{}:VOLT:UNIT? reads '{}', not VPP (the calibration is in Vpp); output "
                                       "switched off; set the unit to Vpp and start again",
                                       dialect_.source, unit)));
  std::string reply;
  if (hal::Status s = session_.query(dialect_.source + ":APPL?", reply); s != hal::Status::ok)
    return fail_off(remember(s));
  return check_applied(reply, frequency_hz, vpp);
}

// OUTP:LOAD? must read INF (9.9E+37): the amplifier's input is high impedance, and the 33500
// scales what it puts out by the load setting, so any other setting multiplies the plate
// amplitude by (R + 50)/R while every readback still agrees with the setpoint.
hal::Status FunctionGenerator::check_load() {
  const std::string cmd = dialect_.output + ":LOAD?";
  double ohm = 0.0;
  if (hal::Status s = session_.query_number(cmd, ohm); s != hal::Status::ok) return fail_off(remember(s));
  if (ohm >= high_z_ohm) return hal::Status::ok;
  return fail_off(refuse(
      hal::Status::error,
      fmt::format("{} reads {:g} ohm, not INF (9.9E+37): the amplifier input is high impedance, so at this "
                  "setting the plate would move {:.3g} times the setpoint; output switched off; someone changed the "
                  "load setting (front panel or another client): set it back to High Z ({}:LOAD INF) and start again",
                  cmd, ohm, ohm > 0.0 ? (ohm + 50.0) / ohm : 0.0, dialect_.output)));
}

// A refused readback leaves the output off (it may be on from the previous point); the
// refusal is what is reported, whatever the switch-off says. A link that failed (a missed
// deadline drops it) is not reconnected here: that costs another deadline, and the caller's
// safe_off() makes the two tries that reach a fresh connection.
hal::Status FunctionGenerator::fail_off(hal::Status s) {
  if (!session_.connected()) return s;
  const std::string error = last_error_, detail = detail_;
  if (session_.command(dialect_.output + " OFF") == hal::Status::ok) output_on_ = false;
  last_error_ = error;
  detail_ = detail;
  return s;
}

// APPL? must read back the setpoint; a difference is named with its size, so a technician can
// tell a rounding instrument from a wrong one.
hal::Status FunctionGenerator::check_applied(const std::string& reply, double frequency_hz, double vpp) {
  auto a = scpi::parse_apply(reply);
  if (!a)
    return fail_off(refuse(hal::Status::error, fmt::format("APPL? reply '{}' is not 'FUNC f,ampl,offs'; output "
                                                           "switched off",
                                                           reply)));
  const double tol = config_.readback_rel_tolerance;
  auto off_by = [](double got, double want) { return (got - want) / std::max(std::fabs(want), 1e-12); };
  const double df = off_by(a->frequency_hz, frequency_hz), dv = off_by(a->amplitude, vpp);
  const bool offset_ok = std::fabs(a->offset_v) <= offset_tolerance_v;
  if (a->function == "SIN" && std::fabs(df) <= tol && std::fabs(dv) <= tol && offset_ok) return hal::Status::ok;
  std::string what = fmt::format("APPL? reads back {} ('{}') for the setpoint SIN {:g} Hz, {:.6g} Vpp, offset 0:",
                                 a->function, reply, frequency_hz, vpp);
  if (a->function != "SIN") what += fmt::format(" the function is {}, not SIN;", a->function);
  if (std::fabs(df) > tol)
    what += fmt::format(" frequency off by {:+.4g} Hz ({:+.3g} %);", a->frequency_hz - frequency_hz, 100 * df);
  if (std::fabs(dv) > tol)
    what += fmt::format(" amplitude off by {:+.4g} Vpp ({:+.3g} %);", a->amplitude - vpp, 100 * dv);
  if (!offset_ok) what += fmt::format(" offset {:+.4g} V, not 0;", a->offset_v);
  what += fmt::format(" tolerance {:g} %; output switched off", 100 * tol);
  return fail_off(refuse(hal::Status::error, what));
}

hal::Status FunctionGenerator::switch_off() {
  hal::Status s = session_.command(dialect_.output + " OFF");
  if (s == hal::Status::ok) output_on_ = false;
  return remember(s);
}

hal::Status FunctionGenerator::read_state(hal::ShakerReadback& out) {
  std::string reply;
  if (hal::Status s = session_.query(dialect_.source + ":APPL?", reply); s != hal::Status::ok) return remember(s);
  auto a = scpi::parse_apply(reply);
  if (!a) return refuse(hal::Status::error, fmt::format("APPL? reply '{}' is not 'FUNC f,ampl,offs'", reply));
  std::string state;
  if (hal::Status s = session_.query(dialect_.output + "?", state); s != hal::Status::ok) return remember(s);
  auto on = scpi::parse_bool(state);
  if (!on) return refuse(hal::Status::error, fmt::format("{}? reply '{}' is not 0/1", dialect_.output, state));
  out.frequency_hz = a->frequency_hz;
  auto mm = config_.calibration.amplitude_mm(a->frequency_hz, a->amplitude);
  out.amplitude_m = mm ? *mm * 1e-3 : std::nan("");
  out.output_on = *on;
  output_on_ = *on;
  return hal::Status::ok;
}

hal::Outcome FunctionGenerator::safe_off() {
  // Two tries: the first may spend itself on a dead link, the second runs on a fresh one.
  std::string report;
  for (int attempt = 0; attempt < 2; ++attempt) {
    hal::Status s = session_.command(dialect_.output + " OFF");
    if (s == hal::Status::ok) {
      std::string state;
      if (session_.query(dialect_.output + "?", state) == hal::Status::ok && scpi::parse_bool(state) == false) {
        output_on_ = false;
        return hal::Outcome::success();
      }
      report = describe_failure(config_.name, session_.endpoint(), dialect_.output + "?", "output still reads on");
    } else {
      report = session_.last_error();
    }
    session_.disconnect();
    session_.reset_backoff();
  }
  last_error_ = "safe_off could not confirm the shaker output is off: " + report +
                "; switch the amplifier off by hand";
  return hal::Outcome::failure(hal::Status::error, last_error_);
}

}  // namespace rheovane::drivers
