#pragma once
// Error messages that name the instrument, its endpoint and the command that failed, so a
// technician reading a log line knows which cable to check.
#include <string>
#include <string_view>

namespace rheovane::drivers {

std::string describe_failure(std::string_view instrument, std::string_view endpoint, std::string_view command,
                             std::string_view what);

}  // namespace rheovane::drivers
