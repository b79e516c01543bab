#include "rheovane/sim/instruments/virtual_instrument_set.hpp"

#include <cmath>

#include <nlohmann/json.hpp>
#include <stdexcept>

namespace rheovane::sim::instruments {

namespace {
double number(const toml::table& t, const char* key, double def, double lo, double hi, const std::string& where) {
  auto node = t[key];
  if (!node) return def;
  auto v = node.value<double>();
  if (!v || *v < lo || *v > hi)
    throw SceneError(where + ": [wire]." + key + " must be a number in " + std::to_string(lo) + ".." + std::to_string(hi));
  return *v;
}
}  // namespace

double shaker_transfer_mm_per_vpp(double f, double g0, double fr, double q, double fc) {
  const double x = f / fr;
  const double resonance = 1.0 / std::sqrt((1.0 - x * x) * (1.0 - x * x) + (x / q) * (x / q));
  return g0 * resonance / std::sqrt(1.0 + (f / fc) * (f / fc));
}

WireSettings parse_wire_settings(const Scene& scene) {
  WireSettings w;
  const std::string where = scene.path.string();
  if (auto counts = scene.table["sensors"]["encoder_counts_per_rev"].value<double>())
    w.encoder_units_per_rev = static_cast<std::uint32_t>(*counts);
  if (auto rate = scene.table["sensors"]["laser_rate_hz"].value<double>()) w.laser_scan_rate_hz = *rate;
  const toml::table* t = scene.table["wire"].as_table();
  if (!t) return w;
  if (auto gain = (*t)["shaker_gain"].as_array()) {
    w.shaker_gain.clear();
    for (auto&& row : *gain) {
      auto r = row.as_array();
      if (!r || r->size() != 2 || !(*r)[0].value<double>() || !(*r)[1].value<double>())
        throw SceneError(where + ": [wire].shaker_gain rows are [frequency_hz, mm_per_vpp]");
      w.shaker_gain.push_back({*(*r)[0].value<double>(), *(*r)[1].value<double>()});
    }
    if (w.shaker_gain.empty()) throw SceneError(where + ": [wire].shaker_gain is empty");
  }
  if ((*t)["shaker_resonance_hz"]) {
    const double fr = number(*t, "shaker_resonance_hz", 500.0, 1.0, 1e5, where);
    const double q = number(*t, "shaker_q", 2.0, 0.1, 1000.0, where);
    const double g0 = number(*t, "shaker_dc_mm_per_vpp", 0.01, 1e-6, 100.0, where);
    const double fc = number(*t, "shaker_rolloff_hz", 1e5, 1.0, 1e6, where);
    // Dense enough (0.25 % steps from 1 Hz to 10 kHz) that interpolating it is the function.
    for (double f = 1.0; f <= 1e4; f *= 1.0025) w.shaker_response.push_back({f, shaker_transfer_mm_per_vpp(f, g0, fr, q, fc)});
  }
  w.laser_range_mm = number(*t, "laser_range_mm", w.laser_range_mm, 0.1, 1000, where);
  w.laser_reference_mm = number(*t, "laser_reference_mm", w.laser_range_mm / 2, 0, w.laser_range_mm, where);
  w.laser_sign = number(*t, "laser_sign", w.laser_sign, -1, 1, where) < 0 ? -1.0 : 1.0;
  w.laser_scan_rate_hz = number(*t, "laser_scan_rate_hz", w.laser_scan_rate_hz, 50, 1500, where);
  w.encoder_units_per_rev = static_cast<std::uint32_t>(number(*t, "encoder_units_per_rev", w.encoder_units_per_rev, 1, 1 << 24, where));
  w.encoder_node = static_cast<std::uint8_t>(number(*t, "encoder_node", w.encoder_node, 1, 127, where));
  w.shaker_port = static_cast<std::uint16_t>(number(*t, "shaker_port", 0, 0, 65535, where));
  w.supply_port = static_cast<std::uint16_t>(number(*t, "supply_port", 0, 0, 65535, where));
  w.encoder_port = static_cast<std::uint16_t>(number(*t, "encoder_port", 0, 0, 65535, where));
  w.encoder_can_interface = (*t)["encoder_can_interface"].value_or(std::string());
  return w;
}

VirtualInstrumentSet::VirtualInstrumentSet(const Scene& scene, std::unique_ptr<hal::Rig> rig)
    : scene_name_(scene.name), settings_(parse_wire_settings(scene)) {
  host_ = std::make_unique<RigHost>(std::move(rig));
  fg_ = std::make_unique<VirtualFunctionGenerator>(
      host_.get(), settings_.shaker_response.empty() ? settings_.shaker_gain : settings_.shaker_response);
  psu_ = std::make_unique<VirtualDcSupply>(host_.get());
  fg_server_ = std::make_unique<ScpiTcpServer>(*fg_, settings_.shaker_port);
  psu_server_ = std::make_unique<ScpiTcpServer>(*psu_, settings_.supply_port);
  VirtualLaserConfig lc;
  lc.measuring_range_mm = settings_.laser_range_mm;
  lc.reference_mm = settings_.laser_reference_mm;
  lc.sign = settings_.laser_sign;
  laser_ = std::make_unique<VirtualLaser>(host_.get(), lc);
  VirtualEncoderConfig ec;
  ec.node = settings_.encoder_node;
  ec.units_per_revolution = settings_.encoder_units_per_rev;
  ec.can_interface = settings_.encoder_can_interface;
  encoder_ = std::make_unique<VirtualEncoder>(host_.get(), ec, settings_.encoder_port);
  const toml::table* faults = scene.table["faults"].as_table();
  auto f = [&](const char* name) {
    return parse_link_faults(faults ? (*faults)[name].as_table() : nullptr, scene.path.string() + ": [faults." + name + "]");
  };
  fg_server_->set_faults(f("shaker"));
  psu_server_->set_faults(f("supply"));
  laser_->set_faults(f("laser"));
  encoder_->set_faults(f("encoder"));
}

VirtualInstrumentSet::~VirtualInstrumentSet() { stop(); }

void VirtualInstrumentSet::start() {
  if (started_) return;
  started_ = true;
  host_->start();
  fg_server_->start();
  psu_server_->start();
  laser_->start();
  encoder_->start();
}

void VirtualInstrumentSet::stop() {
  if (!started_) return;
  started_ = false;
  fg_server_->stop();
  psu_server_->stop();
  laser_->stop();
  encoder_->stop();
  host_->stop();
}

std::map<std::string, std::string> VirtualInstrumentSet::endpoints() const {
  return {{"shaker", fg_server_->address()},
          {"supply", psu_server_->address()},
          {"laser", laser_->address()},
          {"encoder", encoder_->address()}};
}

std::string VirtualInstrumentSet::endpoints_json() const {
  nlohmann::json j;
  j["scene"] = scene_name_;
  j["rig"] = host_->description();
  j["endpoints"] = endpoints();
  j["laser"] = {{"measuring_range_mm", settings_.laser_range_mm},
                {"reference_mm", settings_.laser_reference_mm},
                {"sign", settings_.laser_sign},
                {"baud", 115200}};
  j["encoder"] = {{"node", settings_.encoder_node}, {"units_per_rev", settings_.encoder_units_per_rev}};
  nlohmann::json gain = nlohmann::json::array();
  for (const auto& g : settings_.shaker_gain) gain.push_back({g.frequency_hz, g.mm_per_vpp});
  j["shaker_calibration_mm_per_vpp"] = gain;
  return j.dump();
}

}  // namespace rheovane::sim::instruments
