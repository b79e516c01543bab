#include "rheovane/drivers/driver_error.hpp"

namespace rheovane::drivers {

std::string describe_failure(std::string_view instrument, std::string_view endpoint, std::string_view command,
                             std::string_view what) {
  std::string s;
  s.reserve(instrument.size() + endpoint.size() + command.size() + what.size() + 16);
  s.append(instrument).append(" at ").append(endpoint);
  if (!command.empty()) s.append(", command '").append(command).append("'");
  s.append(": ").append(what);
  return s;
}

}  // namespace rheovane::drivers
