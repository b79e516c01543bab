#include "check_command.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <numbers>
#include <ostream>
#include <thread>

#include <toml++/toml.h>

#include "rheovane/daemon/config.hpp"
#include "rheovane/drivers/hardware_rig.hpp"
#include "rheovane/drivers/serial_stream.hpp"
#include "rheovane/protocols/scpi.hpp"

namespace rheovane::daemon {

namespace {

namespace scpi = protocols::scpi;
using Clock = std::chrono::steady_clock;

// Ctrl-C during the check must still end with the outputs off: the handler only raises a flag
// that every wait below looks at, and the instruments are made safe on the way out.
std::atomic<bool> interrupted{false};
extern "C" void on_signal(int) { interrupted = true; }

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::ok: return "OK";
    case Verdict::warn: return "WARN";
    case Verdict::fail: return "FAIL";
    case Verdict::skip: return "SKIP";
  }
  return "?";
}

// "VOLT:PROT {v},(@{ch})" -> "VOLT:PROT? (@1)": the query form of a dialect's set command.
std::string query_of(const std::string& set_template, int channel) {
  if (set_template.empty()) return {};
  const std::string cmd = drivers::expand_template(set_template, channel, "\x01");
  const auto space = cmd.find(' ');
  std::string header = cmd.substr(0, space), args = space == std::string::npos ? "" : cmd.substr(space + 1);
  if (auto v = args.find('\x01'); v != std::string::npos) args.erase(v, 1);
  if (!args.empty() && args.front() == ',') args.erase(0, 1);
  return header + "?" + (args.empty() ? "" : " " + args);
}

struct Stream {
  std::vector<hal::Sample> samples;
  std::uint64_t invalid = 0, lost = 0;
  [[nodiscard]] double rate_hz() const {
    if (samples.size() < 2) return 0.0;
    return static_cast<double>(samples.size() - 1) / (samples.back().t_s - samples.front().t_s);
  }
};

// Drains a sensor for `seconds` (valid samples kept, flagged ones counted).
template <class Sensor>
Stream collect(Sensor& sensor, double seconds) {
  Stream s;
  std::array<hal::Sample, 512> buf{};
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end && !interrupted) {
    const hal::ReadResult r = sensor.read(buf);
    for (std::uint32_t i = 0; i < r.count; ++i) {
      s.lost += buf[i].lost_before;
      if (buf[i].valid) s.samples.push_back(buf[i]);
      else ++s.invalid;
    }
    if (!r.more) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return s;
}

double stddev(const std::vector<hal::Sample>& x) {
  if (x.size() < 2) return 0.0;
  double mean = 0.0, sq = 0.0;
  for (const auto& s : x) mean += s.value;
  mean /= static_cast<double>(x.size());
  for (const auto& s : x) sq += (s.value - mean) * (s.value - mean);
  return std::sqrt(sq / static_cast<double>(x.size() - 1));
}

// Amplitude of the line at f (a lock-in over the samples' own stamps, mean removed).
double amplitude_at(const std::vector<hal::Sample>& x, double f) {
  if (x.size() < 8) return 0.0;
  double mean = 0.0;
  for (const auto& s : x) mean += s.value;
  mean /= static_cast<double>(x.size());
  double c = 0.0, q = 0.0;
  for (const auto& s : x) {
    const double ph = 2 * std::numbers::pi * f * (s.t_s - x.front().t_s);
    c += (s.value - mean) * std::cos(ph);
    q += (s.value - mean) * std::sin(ph);
  }
  return 2.0 * std::hypot(c, q) / static_cast<double>(x.size());
}

class BringUpCheck {
 public:
  BringUpCheck(const CheckCommand& cmd, DaemonConfig config, drivers::HardwareRigConfig rig, std::ostream& out)
      : cmd_(cmd), config_(std::move(config)), rig_(std::move(rig)), out_(out) {}

  int run() {
    // A step that throws (a device path that cannot be opened...) is one FAIL line; the others
    // still run, and the outputs are made safe at the end in any case.
    using Step = std::pair<const char*, void (BringUpCheck::*)()>;
    const Step steps[] = {{"config", &BringUpCheck::calibration}, {"shaker generator", &BringUpCheck::shaker},
                          {"motor supply", &BringUpCheck::supply},  {"laser", &BringUpCheck::laser},
                          {"encoder", &BringUpCheck::encoder},      {"shaker + laser", &BringUpCheck::drive}};
    for (const auto& [name, step] : steps) {
      if (interrupted) break;
      try {
        (this->*step)();
      } catch (const std::exception& e) {
        add(Verdict::fail, name, "check", e.what());
      }
    }
    make_safe();
    const auto fails = std::count_if(lines_.begin(), lines_.end(), [](const CheckLine& l) { return l.verdict == Verdict::fail; });
    const auto warns = std::count_if(lines_.begin(), lines_.end(), [](const CheckLine& l) { return l.verdict == Verdict::warn; });
    out_ << fmt::format("check: {} FAIL, {} WARN{}\n", fails, warns,
                        fails ? ": fix the FAIL lines before the first sweep" : "");
    return fails ? 1 : 0;
  }

 private:
  void add(Verdict v, std::string instrument, std::string what, std::string detail) {
    lines_.push_back({v, std::move(instrument), std::move(what), std::move(detail)});
    out_ << format_line(lines_.back()) << '\n' << std::flush;
  }

  void calibration();
  void shaker();
  void shaker_as_found(drivers::ScpiSession& s, const drivers::FunctionGeneratorDialect& d);
  void supply();
  void supply_protection(drivers::ScpiSession& s, const drivers::SupplyDialect& d);
  void laser();
  void encoder();
  void drive();
  bool choose_drive(double& f_hz, double& a_mm, std::string& why) const;
  void make_safe();

  const CheckCommand& cmd_;
  DaemonConfig config_;
  drivers::HardwareRigConfig rig_;
  std::ostream& out_;
  std::vector<CheckLine> lines_;
  hal::MonotonicClock clock_;
  std::unique_ptr<drivers::FunctionGenerator> fg_;
  std::unique_ptr<drivers::DcSupply> psu_;
  std::unique_ptr<drivers::OptoNcdtLaser> laser_;
  std::unique_ptr<drivers::CanEncoder> encoder_;
  bool fg_ready_ = false, laser_ready_ = false;
};

void BringUpCheck::calibration() {
  const auto& cal = rig_.shaker.calibration;
  const RigLimits& lim = config_.limits;
  if (cal.empty()) {
    add(Verdict::fail, "config", "shaker calibration",
        "[rig.shaker] calibration is empty: no setpoint can be converted to volts; measure the shaker chain "
        "(mm per Vpp at each frequency) and add calibration = [[f_hz, mm_per_vpp], ...]");
    return;
  }
  if (cal.min_hz() > lim.min_frequency_hz || cal.max_hz() < lim.max_frequency_hz) {
    add(Verdict::fail, "config", "shaker calibration",
        fmt::format("covers {:g}-{:g} Hz but [limits] allows {:g}-{:g} Hz: a sweep outside the table is refused "
                    "point by point; add [rig.shaker] calibration rows or narrow [limits] min/max_frequency_hz",
                    cal.min_hz(), cal.max_hz(), lim.min_frequency_hz, lim.max_frequency_hz));
    return;
  }
  add(Verdict::ok, "config", "shaker calibration",
      fmt::format("{} rows, {:g}-{:g} Hz, covers the [limits] band {:g}-{:g} Hz", cal.points().size(), cal.min_hz(),
                  cal.max_hz(), lim.min_frequency_hz, lim.max_frequency_hz));
}

void BringUpCheck::shaker_as_found(drivers::ScpiSession& s, const drivers::FunctionGeneratorDialect& d) {
  const std::string who = "shaker generator";
  std::string reply;
  if (s.query(d.output + ":LOAD?", reply) == hal::Status::ok) {
    auto ohms = scpi::parse_number(reply);
    if (ohms && *ohms > 1e30)
      add(Verdict::ok, who, "output load as found", "High Z (" + d.output + ":LOAD? " + reply + ")");
    else
      add(Verdict::warn, who, "output load as found",
          fmt::format("{:g} ohm ({}:LOAD? {}): the amplifier input is high impedance, so the shown amplitude is "
                      "half the real one; rheovaned sets LOAD INF at start, but find out who set it (front panel, "
                      "another program) and leave the generator at High Z",
                      ohms.value_or(0.0), d.output, reply));
  }
  if (s.query(d.source + ":VOLT:UNIT?", reply) == hal::Status::ok)
    add(reply == "VPP" ? Verdict::ok : Verdict::warn, who, "amplitude unit as found",
        reply == "VPP" ? "VPP" : reply + " (rheovaned sets VPP at start; the calibration is in mm per Vpp)");
  if (s.query(d.output + "?", reply) == hal::Status::ok) {
    const bool on = reply == "1" || reply == "ON";
    add(on ? Verdict::warn : Verdict::ok, who, "output as found",
        on ? "ON: the shaker was driven before rheovaned touched it; it is switched off now" : "off");
  }
}

void BringUpCheck::shaker() {
  const std::string who = "shaker generator";
  try {
    fg_ = std::make_unique<drivers::FunctionGenerator>(rig_.shaker, drivers::make_scpi_link(rig_.shaker_address));
  } catch (const std::exception& e) {
    add(Verdict::fail, who, "address", std::string(e.what()) + "; fix [rig.shaker] address");
    return;
  }
  const auto& d = drivers::function_generator_dialect(rig_.shaker.dialect);
  drivers::ScpiSession& s = fg_->session();
  std::string idn;
  if (s.query("*IDN?", idn) != hal::Status::ok) {
    add(Verdict::fail, who, "identity", s.last_error() + "; check the cable, power and [rig.shaker] address");
    return;
  }
  add(Verdict::ok, who, "identity", fmt::format("*IDN? {} at {}", idn, fg_->endpoint()));
  shaker_as_found(s, d);
  if (hal::Outcome o = fg_->init(); !o.ok()) {
    add(Verdict::fail, who, "setup (LOAD INF, SIN, VPP, offset 0, output off)", o.message);
    return;
  }
  fg_ready_ = true;
  std::string load, unit;
  const bool read = s.query(d.output + ":LOAD?", load) == hal::Status::ok &&
                    s.query(d.source + ":VOLT:UNIT?", unit) == hal::Status::ok;
  const auto ohms = scpi::parse_number(load);
  if (read && ohms && *ohms > 1e30 && unit == "VPP")
    add(Verdict::ok, who, "setup", "High Z load, VPP, output off, as the calibration assumes");
  else
    add(Verdict::fail, who, "setup",
        fmt::format("after setup the generator reports LOAD {} and unit {}: it did not take the settings; check its "
                    "firmware and the dialect ({})",
                    load, unit, d.name));
}

void BringUpCheck::supply_protection(drivers::ScpiSession& s, const drivers::SupplyDialect& d) {
  const std::string who = "motor supply";
  struct Item {
    const char* what;
    std::string query;
    double want;
    const char* key;
    std::string unit;
  };
  const int ch = rig_.supply.channel;
  for (const Item& it :
       {Item{"over-voltage protection", query_of(d.set_ovp, ch), rig_.supply.ovp_v, "ovp_v", d.voltage_unit},
        Item{"over-current protection", query_of(d.set_ocp, ch), rig_.supply.ocp_a, "ocp_a", d.current_unit}}) {
    if (it.query.empty()) {
      add(Verdict::skip, who, it.what, fmt::format("the {} dialect sets no level for it (docs/DRIVERS.md)", d.name));
      continue;
    }
    double got = 0.0;
    if (s.query_number(it.query, got, it.unit) != hal::Status::ok) {
      add(Verdict::warn, who, it.what, s.last_error() + ": could not read it back; check it on the front panel");
      continue;
    }
    const bool same = std::fabs(got - it.want) <= 1e-3 * std::max(1.0, std::fabs(it.want));
    add(same ? Verdict::ok : Verdict::fail, who, it.what,
        same ? fmt::format("{} = {:g} as [rig.supply] {} says", it.query, got, it.key)
             : fmt::format("{} = {:g}, [rig.supply] {} = {:g}: the supply did not take it; set it on the front "
                           "panel or check the dialect",
                           it.query, got, it.key, it.want));
  }
}

void BringUpCheck::supply() {
  const std::string who = "motor supply";
  try {
    psu_ = std::make_unique<drivers::DcSupply>(rig_.supply, drivers::make_scpi_link(rig_.supply_address));
  } catch (const std::exception& e) {
    add(Verdict::fail, who, "address", std::string(e.what()) + "; fix [rig.supply] address");
    return;
  }
  const auto& d = drivers::supply_dialect(rig_.supply.dialect);
  drivers::ScpiSession& s = psu_->session();
  std::string idn, on;
  if (s.query("*IDN?", idn) != hal::Status::ok) {
    add(Verdict::fail, who, "identity", s.last_error() + "; check the cable, power and [rig.supply] address");
    return;
  }
  add(Verdict::ok, who, "identity", fmt::format("*IDN? {} at {}", idn, psu_->endpoint()));
  const std::string q = drivers::expand_template(d.output_query, rig_.supply.channel);
  if (s.query(q, on) == hal::Status::ok) {
    const bool is_on = on == "1" || on == "ON";
    add(is_on ? Verdict::warn : Verdict::ok, who, "output as found",
        is_on ? q + " " + on + ": the motor was powered before rheovaned touched it; it is switched off now" : "off");
  }
  if (hal::Outcome o = psu_->init(); !o.ok()) {
    add(Verdict::fail, who, "setup (protection, output off)", o.message);
    return;
  }
  add(Verdict::ok, who, "setup", "protection armed, output off");
  supply_protection(s, d);
}

void BringUpCheck::laser() {
  const std::string who = "laser";
  laser_ = std::make_unique<drivers::OptoNcdtLaser>(
      rig_.laser, std::make_unique<drivers::SerialStream>(rig_.laser_device, rig_.laser_baud), clock_);
  if (hal::Outcome o = laser_->init(); !o.ok()) {
    add(Verdict::fail, who, "identity and setup (GET_INFO, range, scan rate)", o.message);
    return;
  }
  laser_ready_ = true;
  add(Verdict::ok, who, "identity and setup",
      fmt::format("GET_INFO matches measuring_range_mm {:g} mm, {:g} Hz asked, at {}", rig_.laser.measuring_range_mm,
                  rig_.laser.scan_rate_hz, laser_->endpoint()));
  const Stream s = collect(*laser_, cmd_.rest_s);
  const double want = laser_->nominal_rate_hz(), rate = s.rate_hz();
  add(std::fabs(rate - want) <= 0.1 * want ? Verdict::ok : Verdict::fail, who, "data rate at rest",
      fmt::format("{:.0f} Hz measured over {:g} s, {:g} Hz configured{}", rate, cmd_.rest_s, want,
                  std::fabs(rate - want) <= 0.1 * want ? "" : ": check scan_rate_hz and the baud rate"));
  const double noise_um = stddev(s.samples) * 1e6;
  const double lsb_um = laser_->resolution_m() * 1e6;
  add(s.invalid == 0 && noise_um < std::max(2.0, 20 * lsb_um) ? Verdict::ok : Verdict::warn, who, "noise at rest",
      fmt::format("{:.3f} um rms over {} samples ({} flagged, resolution {:.3f} um){}", noise_um, s.samples.size(),
                  s.invalid, lsb_um,
                  s.invalid ? ": flagged values mean out of range or no target; check the plate is in range" : ""));
}

void BringUpCheck::encoder() {
  const std::string who = "encoder";
  try {
    encoder_ = std::make_unique<drivers::CanEncoder>(rig_.encoder, drivers::make_can_transport(rig_.encoder_address),
                                                     clock_);
  } catch (const std::exception& e) {
    add(Verdict::fail, who, "address", std::string(e.what()) + "; fix [rig.encoder] address");
    return;
  }
  if (hal::Outcome o = encoder_->init(); !o.ok()) {
    add(Verdict::fail, who, "setup (0x1000, scaling, TPDO1, rate)", o.message);
    return;
  }
  add(Verdict::ok, who, "identity", fmt::format("device type 0x{:08X} (CiA 406) at {}", encoder_->device_type(),
                                                encoder_->endpoint()));
  add(Verdict::ok, who, "scaling", encoder_->scaling());
  const Stream s = collect(*encoder_, cmd_.rest_s);
  const double want = encoder_->nominal_rate_hz(), rate = s.rate_hz();
  const bool rate_ok = std::fabs(rate - want) <= 0.1 * want && s.lost == 0;
  add(rate_ok ? Verdict::ok : Verdict::fail, who, "TPDO1 rate at rest",
      fmt::format("{:.0f} Hz measured over {:g} s ({} frames missing), {:g} Hz configured{}", rate, cmd_.rest_s,
                  s.lost, want, rate_ok ? "" : ": check the bus load, event_timer_ms and the encoder's timer"));
  (void)encoder_->safe_off();  // pre-operational: SDO only, for the identity object
  std::uint32_t vendor = 0, product = 0, revision = 0, serial = 0;
  if (encoder_->sdo_read(0x1018, 1, vendor) == hal::Status::ok && encoder_->sdo_read(0x1018, 2, product) == hal::Status::ok) {
    (void)encoder_->sdo_read(0x1018, 3, revision);
    (void)encoder_->sdo_read(0x1018, 4, serial);
    add(Verdict::ok, who, "identity object 0x1018",
        fmt::format("vendor 0x{:08X}, product {}, revision 0x{:08X}, serial {}", vendor, product, revision, serial));
  } else {
    add(Verdict::warn, who, "identity object 0x1018", encoder_->last_error() + " (optional object; harmless)");
  }
}

bool BringUpCheck::choose_drive(double& f_hz, double& a_mm, std::string& why) const {
  const auto& cal = rig_.shaker.calibration;
  const RigLimits& lim = config_.limits;
  const double lo = std::max(cal.min_hz(), lim.min_frequency_hz), hi = std::min(cal.max_hz(), lim.max_frequency_hz);
  f_hz = cmd_.drive_hz > 0 ? cmd_.drive_hz : std::clamp(60.0, lo, hi);
  if (cal.empty() || f_hz < lo || f_hz > hi) {
    why = fmt::format("{:g} Hz is outside the calibrated and allowed band {:g}-{:g} Hz", f_hz, lo, hi);
    return false;
  }
  // Small and safe: a tenth of the acceleration limit, at most a fifth of the amplitude limit.
  const double w = 2 * std::numbers::pi * f_hz;
  const double safe_m = std::min(0.1 * lim.max_acceleration_m_s2 / (w * w), 0.2 * lim.max_amplitude_m);
  a_mm = cmd_.drive_mm > 0 ? cmd_.drive_mm : safe_m * 1e3;
  if (a_mm * 1e-3 > safe_m * 1.0000001) {
    why = fmt::format("{:g} mm at {:g} Hz is above the check's safe {:.4g} mm (10% of [limits] acceleration, 20% of "
                      "its amplitude)",
                      a_mm, f_hz, safe_m * 1e3);
    return false;
  }
  return true;
}

void BringUpCheck::drive() {
  const std::string who = "shaker + laser";
  if (!cmd_.drive) {
    add(Verdict::skip, who, "drive test", "not run: --drive --yes drives the shaker at a small amplitude for 2 s");
    return;
  }
  if (!cmd_.yes) {
    add(Verdict::fail, who, "drive test", "--drive switches the shaker on: confirm with --yes");
    return;
  }
  if (!fg_ready_ || !laser_ready_) {
    add(Verdict::skip, who, "drive test", "not run: the generator or the laser failed above");
    return;
  }
  double f = 0.0, a_mm = 0.0;
  std::string why;
  if (!choose_drive(f, a_mm, why)) {
    add(Verdict::fail, who, "drive test", why + "; pick --drive-hz / --drive-mm inside");
    return;
  }
  (void)collect(*laser_, 0.05);  // drop what the rest measurement left
  const hal::Outcome on = fg_->set_sine(f, a_mm * 1e-3);
  if (!on.ok()) {
    (void)fg_->off();
    add(Verdict::fail, who, "drive test", on.message);
    return;
  }
  (void)collect(*laser_, 0.3);  // let the plate settle
  const Stream s = collect(*laser_, cmd_.drive_s);
  const hal::Outcome off = fg_->off();
  const double got_mm = amplitude_at(s.samples, f) * 1e3;
  const double ratio = a_mm > 0 ? got_mm / a_mm : 0.0;
  const Verdict v = !off.ok() ? Verdict::fail
                    : std::fabs(ratio - 1) <= 0.2 ? Verdict::ok
                    : std::fabs(ratio - 1) <= 0.5 ? Verdict::warn
                                                  : Verdict::fail;
  add(v, who, "drive test",
      fmt::format("{:g} Hz, {:.4g} mm asked, laser measured {:.4g} mm ({:+.0f}%){}{}", f, a_mm, got_mm, (ratio - 1) * 100,
                  v == Verdict::ok ? "" : ": re-measure the calibration row near this frequency (mm per Vpp), check "
                                          "the generator's LOAD and the laser's sign/range",
                  off.ok() ? "" : "; switching off failed: " + off.message + " - switch the amplifier off by hand"));
}

void BringUpCheck::make_safe() {
  std::vector<std::string> failed;
  // Also when its setup failed: an output found on must still go off.
  if (fg_)
    if (hal::Outcome o = fg_->safe_off(); !o.ok()) failed.push_back(o.message);
  if (psu_)
    if (hal::Outcome o = psu_->safe_off(); !o.ok()) failed.push_back(o.message);
  if (laser_) (void)laser_->safe_off();
  if (encoder_) (void)encoder_->safe_off();
  if (!failed.empty()) {
    std::string all;
    for (const auto& f : failed) all += (all.empty() ? "" : "; ") + f;
    add(Verdict::fail, "rig", "outputs off at the end", all + " - switch the amplifier and supply off by hand");
  }
}

}  // namespace

std::string format_line(const CheckLine& l) {
  return fmt::format("{:<4}  {:<17} {}: {}", verdict_name(l.verdict), l.instrument, l.what, l.detail);
}

CLI::App* add_check_command(CLI::App& app, CheckCommand& command) {
  auto* check = app.add_subcommand("check", "bring-up check of the lab rig in --config: identify each instrument, "
                                            "read its settings, measure the sensors at rest (docs/DRIVERS.md)");
  check->fallthrough();  // --config belongs to the top level
  check->add_flag("--drive", command.drive, "also drive the shaker at a small amplitude for 2 s (needs --yes)");
  check->add_flag("--yes", command.yes, "confirm --drive: the shaker will move");
  check->add_option("--rest-seconds", command.rest_s, "how long the sensors are read at rest (default 2)")
      ->check(CLI::Range(0.2, 60.0));
  check->add_option("--drive-hz", command.drive_hz, "drive frequency (default: near 60 Hz inside the calibration)")
      ->check(CLI::Range(0.1, 10000.0));
  check->add_option("--drive-mm", command.drive_mm, "drive amplitude in mm (default and most: a safe small one)")
      ->check(CLI::Range(1e-6, 1.0));
  return check;
}

int run_check_command(const CheckCommand& command, const std::string& config_path, std::ostream& out) {
  if (config_path.empty()) {
    out << "rheovaned check: needs --config FILE with the lab rig's [rig] section (docs/DRIVERS.md)\n";
    return 2;
  }
  DaemonConfig config;
  drivers::HardwareRigConfig rig;
  try {
    config = load_config(config_path);
    toml::table table = toml::parse_file(config_path);
    const toml::table* r = table["rig"].as_table();
    if (!r) throw std::invalid_argument(config_path + ": no [rig] section: describe the lab's instruments there");
    rig = drivers::parse_rig_config(*r, config_path + " [rig]");
  } catch (const std::exception& e) {
    out << "FAIL  config            " << e.what() << '\n';
    return 2;
  }
  interrupted = false;
  auto old_int = std::signal(SIGINT, on_signal);
  auto old_term = std::signal(SIGTERM, on_signal);
  int rc = 1;
  try {
    rc = BringUpCheck(command, std::move(config), std::move(rig), out).run();
  } catch (const std::exception& e) {
    out << "FAIL  check             " << e.what() << '\n';
  }
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  if (interrupted) out << "check: interrupted; outputs were switched off\n";
  return interrupted ? 1 : rc;
}

}  // namespace rheovane::daemon
