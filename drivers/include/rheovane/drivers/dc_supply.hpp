#pragma once
// The vane motor's dc supply as a hal::MotorSupply. The command set is table-driven: a
// dialect is a row of command templates ({ch} = channel, {v} = value), so Keysight E36xx or
// Aim-TTi supplies are added by data, not code. OVP, the current limit and OCP are set at init
// and after every reconnect, in that order, as each model's OCP works (docs/DRIVERS.md):
// a separate trip level (DP832, MX) sits at ocp_a, at or above the current limit, so the
// limit's constant current holds the motor's inrush below it; where the OCP is the current
// limit itself (E36312A) it gets a delay (ocp_delay_s) longer than the inrush.
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rheovane/drivers/scpi_session.hpp"
#include "rheovane/hal/instruments.hpp"

namespace rheovane::drivers {

// How a model's over-current protection decides to trip.
enum class OcpKind {
  level,             // a trip level of its own (set_ocp), compared with the output current
  at_current_limit,  // no level: trips when the output has been in constant current for the delay
};

struct SupplyDialect {
  std::string name;        // "rigol-dp832"
  std::string idn_model;   // substring of the *IDN? model field; empty: any
  std::string set_voltage, set_current;
  std::string set_ovp, enable_ovp, set_ocp, enable_ocp;  // empty: not supported by the model
  std::string output_on, output_off, output_query;
  std::string measure_voltage, measure_current;
  std::string voltage_unit, current_unit;  // suffix on measurement replies ("V", "A") or empty
  bool has_error_queue = true;
  bool clear_status = true;  // *CLS at init
  OcpKind ocp_kind = OcpKind::level;
  std::string set_ocp_delay;     // at_current_limit: the time in CC before the trip; empty: none
  double max_ocp_delay_s = 0.0;  // the longest delay the model takes
};
const std::vector<SupplyDialect>& supply_dialects();
const SupplyDialect& supply_dialect(const std::string& name);  // throws, listing known names
// Fills {ch} and {v}.
std::string expand_template(const std::string& tmpl, int channel, const std::string& value = {});

struct DcSupplyConfig {
  std::string name = "motor supply (Rigol DP832)";
  std::string dialect = "rigol-dp832";
  int channel = 1;
  double max_voltage_v = 6.0;  // software limit; setpoints above are refused
  double ovp_v = 3.5;
  double ocp_a = 1.0;         // the trip current; also the current limit until set_current_limit()
  double ocp_delay_s = 0.1;   // at_current_limit models: longer than the motor's inrush
  ScpiTiming timing;
};

class DcSupply final : public hal::MotorSupply {
 public:
  DcSupply(DcSupplyConfig config, std::unique_ptr<ScpiLink> link);

  [[nodiscard]] std::string name() const override { return config_.name; }
  [[nodiscard]] std::string endpoint() const override { return session_.endpoint(); }
  hal::Outcome init() override;
  hal::Outcome safe_off() override;
  hal::Outcome set_voltage(double volts) override;
  hal::Outcome set_current_limit(double amps) override;
  hal::Outcome set_output(bool on) override;
  hal::Outcome measure(hal::MotorReadback& out) override;

  [[nodiscard]] const std::string& last_error() const { return last_error_; }
  ScpiSession& session() { return session_; }

 private:
  hal::Status apply_voltage(double volts);
  hal::Status apply_current_limit(double amps);
  hal::Status switch_output(bool on);
  hal::Status read_measurement(hal::MotorReadback& out);
  // Ok, or the failure worded around what was asked ("set voltage 3 V"), with the endpoint
  // and the device's detail; also kept as last_error().
  hal::Outcome outcome(hal::Status s, std::string_view asked);
  hal::Status run(const std::string& tmpl, const std::string& value = {});
  hal::Status remember(hal::Status s);
  hal::Status refuse(hal::Status s, const std::string& what);
  hal::Status query_state(bool& on);
  hal::Status arm_protection();
  hal::Status ensure_armed();

  DcSupplyConfig config_;
  const SupplyDialect& dialect_;
  ScpiSession session_;
  std::string last_error_;
  std::string detail_;  // what failed, without the instrument and endpoint (they are added once)
  int armed_at_reconnects_ = -1;  // session reconnect count when OVP/OCP were last armed
  std::optional<double> limit_a_;  // the last current limit set; sent again when re-arming
};

}  // namespace rheovane::drivers
