#include "rheovane/drivers/hardware_rig.hpp"

#include <filesystem>
#include <set>
#include <stdexcept>

#include "rheovane/drivers/serial_stream.hpp"
#include "rheovane/drivers/tcp_stream.hpp"
#include "rheovane/drivers/usbtmc_link.hpp"

namespace rheovane::drivers {

namespace {

class TableReader {
 public:
  TableReader(const toml::table* t, std::string where) : t_(t), where_(std::move(where)) {}
  void known(std::initializer_list<const char*> keys) const {
    if (!t_) return;
    std::set<std::string> k(keys.begin(), keys.end());
    for (auto&& [key, v] : *t_)
      if (!k.count(std::string(key.str())))
        throw std::invalid_argument(where_ + "." + std::string(key.str()) + ": unknown key");
  }
  std::string text(const char* key, const std::string& def, bool required = false) const {
    auto v = t_ ? (*t_)[key].value<std::string>() : std::nullopt;
    if (!v && required) throw std::invalid_argument(where_ + "." + key + ": required (a string)");
    return v.value_or(def);
  }
  double number(const char* key, double def, double lo, double hi) const {
    if (!t_ || !(*t_)[key]) return def;
    auto v = (*t_)[key].value<double>();
    if (!v || *v < lo || *v > hi)
      throw std::invalid_argument(where_ + "." + key + ": must be a number in " + std::to_string(lo) + ".." +
                                  std::to_string(hi));
    return *v;
  }
  const toml::table* table() const { return t_; }
  const std::string& where() const { return where_; }

 private:
  const toml::table* t_;
  std::string where_;
};

class LabRig final : public hal::Rig {
 public:
  explicit LabRig(const HardwareRigConfig& c) : description_(c.description) {
    shaker_ = std::make_unique<FunctionGenerator>(c.shaker, make_scpi_link(c.shaker_address));
    motor_ = std::make_unique<DcSupply>(c.supply, make_scpi_link(c.supply_address));
    laser_ = std::make_unique<OptoNcdtLaser>(c.laser, std::make_unique<SerialStream>(c.laser_device, c.laser_baud), clock_);
    encoder_ = std::make_unique<CanEncoder>(c.encoder, make_can_transport(c.encoder_address), clock_);
    for (hal::Instrument* i : {static_cast<hal::Instrument*>(shaker_.get()), static_cast<hal::Instrument*>(motor_.get()),
                               static_cast<hal::Instrument*>(laser_.get()), static_cast<hal::Instrument*>(encoder_.get())}) {
      hal::Outcome o = i->init();
      if (!o.ok()) {
        (void)safe_off_all();
        throw std::runtime_error(o.message);
      }
    }
    description_ += " (shaker " + shaker_->endpoint() + ", supply " + motor_->endpoint() + ", laser " +
                    laser_->endpoint() + ", encoder " + encoder_->endpoint() + ")";
  }
  ~LabRig() override {
    (void)safe_off_all();
    (void)laser_->safe_off();
    (void)encoder_->safe_off();
  }
  std::string description() const override { return description_; }
  hal::Clock& clock() override { return clock_; }
  hal::ShakerDrive& shaker() override { return *shaker_; }
  hal::MotorSupply& motor() override { return *motor_; }
  hal::AngleSensor& angle() override { return *encoder_; }
  hal::DisplacementSensor& displacement() override { return *laser_; }

 private:
  std::string description_;
  hal::MonotonicClock clock_;  // stamps every sample on receipt (docs/DRIVERS.md, "Clock")
  std::unique_ptr<FunctionGenerator> shaker_;
  std::unique_ptr<DcSupply> motor_;
  std::unique_ptr<OptoNcdtLaser> laser_;
  std::unique_ptr<CanEncoder> encoder_;
};

}  // namespace

std::unique_ptr<ScpiLink> make_scpi_link(const std::string& address) {
  if (address.rfind("tcp://", 0) == 0) return std::make_unique<LineLink>(make_tcp_stream(address));
  if (address.rfind("usbtmc://", 0) == 0) {
    std::string rest = address.substr(9);
    std::string serial;
    if (auto slash = rest.find('/'); slash != std::string::npos) {
      serial = rest.substr(slash + 1);
      rest = rest.substr(0, slash);
    }
    auto colon = rest.find(':');
    if (colon == std::string::npos) throw std::invalid_argument("USBTMC address '" + address + "' must be usbtmc://VID:PID");
    auto vid = static_cast<std::uint16_t>(std::stoul(rest.substr(0, colon), nullptr, 16));
    auto pid = static_cast<std::uint16_t>(std::stoul(rest.substr(colon + 1), nullptr, 16));
    return std::make_unique<UsbtmcLink>(std::make_unique<LibusbBulkSeam>(vid, pid, serial));
  }
  if (address.rfind("serial://", 0) == 0) {
    std::string rest = address.substr(9);
    int baud = 9600;
    if (auto at = rest.rfind('@'); at != std::string::npos) {
      baud = std::atoi(rest.c_str() + at + 1);
      rest = rest.substr(0, at);
    }
    return std::make_unique<LineLink>(std::make_unique<SerialStream>(rest, baud));
  }
  throw std::invalid_argument("SCPI address '" + address + "' must be tcp://, usbtmc:// or serial://");
}

HardwareRigConfig parse_rig_config(const toml::table& rig, const std::string& where) {
  HardwareRigConfig c;
  TableReader top(&rig, where + " [rig]");
  top.known({"description", "shaker", "supply", "laser", "encoder"});
  c.description = top.text("description", c.description);

  TableReader s(rig["shaker"].as_table(), where + " [rig.shaker]");
  s.known({"address", "dialect", "name", "max_vpp", "calibration", "calibration_file", "reply_timeout_ms",
           "connect_timeout_ms"});
  c.shaker_address = s.text("address", "", true);
  c.shaker.dialect = s.text("dialect", c.shaker.dialect);
  c.shaker.name = s.text("name", c.shaker.name);
  c.shaker.max_vpp = s.number("max_vpp", c.shaker.max_vpp, 0.001, 20.0);
  c.shaker.timing.reply_timeout = Millis(static_cast<long>(s.number("reply_timeout_ms", 500, 10, 60000)));
  c.shaker.timing.connect_timeout = Millis(static_cast<long>(s.number("connect_timeout_ms", 1000, 10, 60000)));
  std::vector<CalibrationPoint> cal;
  if (auto arr = s.table() ? (*s.table())["calibration"].as_array() : nullptr) {
    for (auto&& row : *arr) {
      auto r = row.as_array();
      if (!r || r->size() != 2 || !(*r)[0].value<double>() || !(*r)[1].value<double>())
        throw std::invalid_argument(s.where() + ".calibration: rows are [frequency_hz, mm_per_vpp]");
      cal.push_back({*(*r)[0].value<double>(), *(*r)[1].value<double>()});
    }
  }
  // A measured table (rheovane calibrate) outranks the rows typed in by hand.
  c.shaker.calibration_file = s.text("calibration_file", "");
  if (!c.shaker.calibration_file.empty() && std::filesystem::exists(c.shaker.calibration_file)) {
    c.shaker.calibration = read_calibration_file(c.shaker.calibration_file).table;
  } else {
    try {
      c.shaker.calibration = CalibrationTable(cal);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(s.where() + ".calibration: " + e.what() +
                                  (c.shaker.calibration_file.empty() ? "" : " (calibration_file " +
                                                                                c.shaker.calibration_file + " does not exist yet)"));
    }
  }
  (void)function_generator_dialect(c.shaker.dialect);  // throws listing the known dialects

  TableReader p(rig["supply"].as_table(), where + " [rig.supply]");
  p.known({"address", "dialect", "name", "channel", "max_voltage_v", "ovp_v", "ocp_a", "ocp_delay_s",
           "reply_timeout_ms"});
  c.supply_address = p.text("address", "", true);
  c.supply.dialect = p.text("dialect", c.supply.dialect);
  c.supply.name = p.text("name", c.supply.name);
  c.supply.channel = static_cast<int>(p.number("channel", 1, 1, 9));
  c.supply.max_voltage_v = p.number("max_voltage_v", c.supply.max_voltage_v, 0, 60);
  c.supply.ovp_v = p.number("ovp_v", c.supply.ovp_v, 0.01, 66);
  c.supply.ocp_a = p.number("ocp_a", c.supply.ocp_a, 0.001, 10);
  c.supply.ocp_delay_s = p.number("ocp_delay_s", c.supply.ocp_delay_s, 0, 10);  // the dialect's own range is checked by DcSupply
  c.supply.timing.reply_timeout = Millis(static_cast<long>(p.number("reply_timeout_ms", 500, 10, 60000)));
  (void)supply_dialect(c.supply.dialect);

  TableReader l(rig["laser"].as_table(), where + " [rig.laser]");
  l.known({"device", "baud", "name", "measuring_range_mm", "reference_mm", "sign", "scan_rate_hz", "ild1401_words",
           "stall_timeout_ms"});
  c.laser_device = l.text("device", "", true);
  c.laser_baud = static_cast<int>(l.number("baud", 115200, 9600, 921600));
  c.laser.name = l.text("name", c.laser.name);
  c.laser.measuring_range_mm = l.number("measuring_range_mm", c.laser.measuring_range_mm, 0.1, 1000);
  c.laser.reference_mm = l.number("reference_mm", c.laser.measuring_range_mm / 2, 0, c.laser.measuring_range_mm);
  c.laser.sign = l.number("sign", c.laser.sign, -1, 1) < 0 ? -1.0 : 1.0;
  c.laser.scan_rate_hz = l.number("scan_rate_hz", c.laser.scan_rate_hz, 50, 1500);
  if (l.table() && l.table()->contains("ild1401_words"))
    throw std::invalid_argument(l.where() + ".ild1401_words: removed: the driver speaks the ILD1402 protocol "
                                            "only and refuses a sensor that runs the ILD1401 protocol (---R) at "
                                            "start-up; switch the sensor to the ILD1402 protocol and delete this key");
  c.laser.stall_timeout = Millis(static_cast<long>(l.number("stall_timeout_ms", 200, 10, 10000)));

  TableReader e(rig["encoder"].as_table(), where + " [rig.encoder]");
  e.known({"address", "name", "node", "event_timer_ms", "heartbeat_ms", "direction", "sdo_timeout_ms"});
  c.encoder_address = e.text("address", "", true);
  c.encoder.name = e.text("name", c.encoder.name);
  c.encoder.node = static_cast<std::uint8_t>(e.number("node", 1, 1, 127));
  c.encoder.event_timer_ms = static_cast<std::uint16_t>(e.number("event_timer_ms", 2, 1, 65535));
  c.encoder.heartbeat_ms = static_cast<std::uint16_t>(e.number("heartbeat_ms", 100, 1, 65535));
  c.encoder.direction = e.number("direction", 1, -1, 1) < 0 ? -1.0 : 1.0;
  c.encoder.sdo_timeout = Millis(static_cast<long>(e.number("sdo_timeout_ms", 100, 5, 10000)));
  return c;
}

std::unique_ptr<hal::Rig> make_hardware_rig(const HardwareRigConfig& config) { return std::make_unique<LabRig>(config); }

}  // namespace rheovane::drivers
