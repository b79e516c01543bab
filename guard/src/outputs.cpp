#include "rheovane/guard/outputs.hpp"

#include <fmt/format.h>

#include <stdexcept>
#include <thread>

#include <toml++/toml.h>

#include "rheovane/drivers/dc_supply.hpp"
#include "rheovane/drivers/function_generator.hpp"

namespace rheovane::guard {
namespace {

using Clock = std::chrono::steady_clock;
constexpr auto retry_pause = std::chrono::milliseconds(200);

// parse_rig_config wants every [rig] table; the outputs need two. The sensors' tables are
// replaced by placeholders so that only the shaker's and the supply's keys are checked.
toml::table outputs_only(const toml::table& rig) {
  toml::table t;
  if (auto d = rig["description"]) t.insert("description", *d.node());
  if (auto s = rig["shaker"]) t.insert("shaker", *s.node());
  if (auto p = rig["supply"]) t.insert("supply", *p.node());
  t.insert("laser", toml::table{{"device", "(not needed to switch the outputs off)"}});
  t.insert("encoder", toml::table{{"address", "(not needed to switch the outputs off)"}});
  return t;
}

// Runs one instrument's safe_off() until it confirms or the deadline passes. `make` builds the
// driver (it may throw on a bad address); the driver is kept between tries.
template <typename Make>
OutputReport switch_off(Make make, Clock::time_point deadline) {
  OutputReport r;
  decltype(make()) driver;
  for (;;) {
    ++r.attempts;
    try {
      if (!driver) driver = make();
      r.instrument = driver->name();
      r.endpoint = driver->endpoint();
      const hal::Outcome o = driver->safe_off();
      if (o.ok()) {
        r.off = true;
        r.detail.clear();
        return r;
      }
      r.detail = o.message;
    } catch (const std::exception& e) {
      r.detail = e.what();
    }
    if (Clock::now() + retry_pause >= deadline) return r;
    std::this_thread::sleep_for(retry_pause);
  }
}

std::string describe(const char* what, const OutputReport& r) {
  if (r.off) return fmt::format("{} off (confirmed by readback, {} at {})", what, r.instrument, r.endpoint);
  return fmt::format("{} NOT confirmed off after {} tries ({} at {}: {})", what, r.attempts, r.instrument,
                     r.endpoint.empty() ? "?" : r.endpoint, r.detail);
}

}  // namespace

std::optional<drivers::HardwareRigConfig> load_outputs_config(const std::filesystem::path& config) {
  toml::table table;
  try {
    table = toml::parse_file(config.string());
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(config.string() + ": not valid TOML: " + std::string(e.description()));
  }
  const toml::table* rig = table["rig"].as_table();
  if (!rig) return std::nullopt;
  return drivers::parse_rig_config(outputs_only(*rig), config.string());
}

std::string OffReport::summary() const {
  std::string s = describe("shaker output", shaker) + "; " + describe("motor supply output", supply);
  s += fmt::format("; {:.3f} s", elapsed_s);
  if (!all_off()) s += "; switch the amplifier and the supply off by hand";
  return s;
}

OffReport switch_outputs_off(const drivers::HardwareRigConfig& rig, std::chrono::milliseconds give_up_after) {
  const auto start = Clock::now();
  const auto deadline = start + give_up_after;
  OffReport report;
  // Both at once: a generator that does not answer must not delay the supply, nor the reverse.
  std::thread supply([&] {
    report.supply = switch_off(
        [&] { return std::make_unique<drivers::DcSupply>(rig.supply, drivers::make_scpi_link(rig.supply_address)); },
        deadline);
  });
  report.shaker = switch_off(
      [&] {
        return std::make_unique<drivers::FunctionGenerator>(rig.shaker, drivers::make_scpi_link(rig.shaker_address));
      },
      deadline);
  supply.join();
  if (report.shaker.endpoint.empty()) report.shaker.endpoint = rig.shaker_address;
  if (report.supply.endpoint.empty()) report.supply.endpoint = rig.supply_address;
  if (report.shaker.instrument.empty()) report.shaker.instrument = rig.shaker.name;
  if (report.supply.instrument.empty()) report.supply.instrument = rig.supply.name;
  report.elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
  return report;
}

}  // namespace rheovane::guard
