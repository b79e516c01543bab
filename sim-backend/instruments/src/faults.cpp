#include "rheovane/sim/instruments/faults.hpp"

#include <set>
#include <stdexcept>

namespace rheovane::sim::instruments {

LinkFaults parse_link_faults(const toml::table* t, const std::string& where) {
  LinkFaults f;
  if (!t) return f;
  static const std::set<std::string> known = {"drop_probability", "garble_probability", "reply_delay_ms",
                                              "disconnect_after", "refuse_connections", "error_on",
                                              "error_code", "error_message", "sensor_error_code",
                                              "sensor_error_every", "heartbeat_lost", "seed",
                                              "drop_every", "garble_every"};
  for (auto&& [k, v] : *t) {
    if (!known.count(std::string(k.str())))
      throw std::invalid_argument(where + ": unknown fault key '" + std::string(k.str()) + "'");
  }
  auto num = [&](const char* key, double def, double lo, double hi) {
    auto v = (*t)[key].value<double>();
    if (!v) return def;
    if (*v < lo || *v > hi)
      throw std::invalid_argument(where + "." + key + " = " + std::to_string(*v) + " is outside " +
                                  std::to_string(lo) + ".." + std::to_string(hi));
    return *v;
  };
  f.drop_probability = num("drop_probability", 0.0, 0.0, 1.0);
  f.garble_probability = num("garble_probability", 0.0, 0.0, 1.0);
  f.reply_delay = std::chrono::milliseconds(static_cast<long>(num("reply_delay_ms", 0, 0, 60000)));
  f.disconnect_after = static_cast<int>(num("disconnect_after", 0, 0, 1e9));
  f.refuse_connections = (*t)["refuse_connections"].value_or(false);
  f.error_on = (*t)["error_on"].value_or(std::string());
  f.error_code = static_cast<int>(num("error_code", -222, -999, 999));
  f.error_message = (*t)["error_message"].value_or(std::string("Data out of range"));
  f.sensor_error_code = static_cast<int>(num("sensor_error_code", 0, 0, 16383));
  f.sensor_error_every = static_cast<int>(num("sensor_error_every", 0, 0, 1e9));
  f.drop_every = static_cast<int>(num("drop_every", 0, 0, 1e9));
  f.garble_every = static_cast<int>(num("garble_every", 0, 0, 1e9));
  f.heartbeat_lost = (*t)["heartbeat_lost"].value_or(false);
  f.seed = static_cast<std::uint64_t>(num("seed", 1, 0, 1e15));
  return f;
}

}  // namespace rheovane::sim::instruments
