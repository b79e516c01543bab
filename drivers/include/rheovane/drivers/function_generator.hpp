#pragma once
// The shaker chain's signal generator (Keysight 33500B / 33220A dialect) as a hal::ShakerDrive.
// Displacement amplitude A [m] is turned into generator Vpp through the per-frequency
// calibration table; every setting is followed by an error-queue drain. At every point the load
// setting (OUTP:LOAD? must be INF: the amplifier input is high impedance) is checked before any
// setting, and the load, unit and APPL? are read back before OUTP ON: any mismatch leaves the
// output off.
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "rheovane/drivers/calibration_table.hpp"
#include "rheovane/drivers/scpi_session.hpp"
#include "rheovane/hal/instruments.hpp"

namespace rheovane::drivers {

// How one model family spells the commands the driver uses (table-driven: a model is data).
struct FunctionGeneratorDialect {
  std::string name;           // "keysight-33500b"
  std::string idn_model;      // substring of *IDN? model field, "33522B"/"33220A"...; empty: any
  std::string source;         // ":SOUR1" or "" (single-channel models)
  std::string output;         // ":OUTP1" or ":OUTP"
  double max_vpp_hiz = 20.0;  // instrument limit into a high-impedance load
};
const std::vector<FunctionGeneratorDialect>& function_generator_dialects();
// Throws std::invalid_argument listing the known dialects.
const FunctionGeneratorDialect& function_generator_dialect(const std::string& name);

struct FunctionGeneratorConfig {
  std::string name = "shaker generator (Keysight 33500B)";
  std::string dialect = "keysight-33500b";
  CalibrationTable calibration;
  std::string calibration_file;          // where a calibration run writes the table ("" : none configured)
  double max_vpp = 10.0;                 // software limit, below the amplifier's input rating
  double readback_rel_tolerance = 1e-6;  // APPL? must equal the setpoint to this fraction
  ScpiTiming timing;
};

class FunctionGenerator final : public hal::ShakerDrive {
 public:
  FunctionGenerator(FunctionGeneratorConfig config, std::unique_ptr<ScpiLink> link);

  [[nodiscard]] std::string name() const override { return config_.name; }
  [[nodiscard]] std::string endpoint() const override { return session_.endpoint(); }
  hal::Outcome init() override;
  hal::Outcome safe_off() override;
  hal::Outcome set_sine(double frequency_hz, double amplitude_m) override;
  hal::Outcome off() override;
  hal::Outcome readback(hal::ShakerReadback& out) override;

  [[nodiscard]] const std::string& last_error() const { return last_error_; }
  [[nodiscard]] const protocols::scpi::Identity& identity() const { return identity_; }
  ScpiSession& session() { return session_; }

 private:
  hal::Status apply_sine(double frequency_hz, double amplitude_m);
  hal::Status switch_off();
  hal::Status read_state(hal::ShakerReadback& out);
  // Ok, or the failure worded around what was asked ("set sine 100 Hz, 0.02 mm"), with the
  // endpoint and the device's detail; also kept as last_error().
  hal::Outcome outcome(hal::Status s, std::string_view asked);
  hal::Status check_applied(const std::string& reply, double frequency_hz, double vpp);
  hal::Status check_load();
  hal::Status verify_setpoint(double frequency_hz, double vpp);
  hal::Status fail_off(hal::Status s);
  hal::Status configure_output();
  hal::Status remember(hal::Status s);
  hal::Status refuse(hal::Status s, const std::string& what);

  FunctionGeneratorConfig config_;
  const FunctionGeneratorDialect& dialect_;
  ScpiSession session_;
  protocols::scpi::Identity identity_;
  std::string last_error_;
  std::string detail_;  // what failed, without the instrument and endpoint (they are added once)
  bool output_on_ = false;
  int configured_at_reconnects_ = -1;  // session reconnect count when configure_output() last ran
};

}  // namespace rheovane::drivers
