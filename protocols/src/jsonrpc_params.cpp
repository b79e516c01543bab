// Parameter helpers for handlers: each failure becomes -32602 with a message a technician can act
// on (which parameter, what was wrong, the allowed range and unit), plus the same facts as data.
#include <array>
#include <charconv>
#include <cmath>
#include <string>
#include <utility>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::jsonrpc {
namespace {

// Shortest text that reads back as the same double: 0.001 -> "0.001", 5 -> "5".
std::string format_number(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  std::array<char, 64> buffer{};
  const auto [end, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  if (ec != std::errc{}) return std::to_string(value);
  return std::string(buffer.data(), end);
}

std::string describe_value(const json& value) {
  std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  if (value.is_null()) return "null";
  if (value.is_boolean()) return "a boolean (" + text + ")";
  if (value.is_number()) return "a number (" + text + ")";
  if (value.is_string()) return "a string (" + text + ")";
  if (value.is_array()) return "an array";
  return "an object";
}

std::string range_text(const std::string& name, double min, double max) {
  std::string text = "[" + format_number(min) + ", " + format_number(max) + "]";
  if (const auto unit = unit_from_parameter_name(name); !unit.empty()) text += " " + unit;
  return text;
}

[[noreturn]] void fail(const std::string& name, const std::string& message, json extra = json::object()) {
  extra["parameter"] = name;
  throw RpcError(code::invalid_params, message, std::move(extra));
}

// Named parameters only: positional arrays would make every call site depend on an order.
const json* find_parameter(const json& params, const std::string& name) {
  if (params.is_null()) return nullptr;
  if (!params.is_object()) {
    fail(name, "invalid params: parameters must be given by name, as an object such as {\"" + name +
                   "\": ...}; got " + describe_value(params));
  }
  const auto it = params.find(name);
  if (it == params.end() || it->is_null()) return nullptr;
  return &*it;
}

double checked_number(const json& value, const std::string& name, double min, double max) {
  const json range{{"min", min}, {"max", max}, {"unit", unit_from_parameter_name(name)}};
  if (!value.is_number()) {
    fail(name, "invalid parameter '" + name + "': expected a number in " + range_text(name, min, max) + ", got " +
                   describe_value(value),
         range);
  }
  const double number = value.get<double>();
  if (!std::isfinite(number)) {
    fail(name, "invalid parameter '" + name + "': " + format_number(number) + " is not a finite number; allowed range " +
                   range_text(name, min, max),
         range);
  }
  if (number < min || number > max) {
    json data = range;
    data["value"] = number;
    fail(name, "invalid parameter '" + name + "': " + format_number(number) + " is outside the allowed range " +
                   range_text(name, min, max),
         std::move(data));
  }
  return number;
}

long long checked_integer(const json& value, const std::string& name, long long min, long long max) {
  const auto range_str = "[" + std::to_string(min) + ", " + std::to_string(max) + "]";
  const json range{{"min", min}, {"max", max}};
  const bool whole = value.is_number_integer() ||
                     (value.is_number_float() && std::isfinite(value.get<double>()) &&
                      std::floor(value.get<double>()) == value.get<double>());
  if (!whole) {
    fail(name, "invalid parameter '" + name + "': expected a whole number in " + range_str + ", got " + describe_value(value),
         range);
  }
  // Compare as double first so huge values (beyond long long) are reported, not wrapped.
  const double approx = value.get<double>();
  const auto outside = [&] {
    json data = range;
    data["value"] = value;
    fail(name, "invalid parameter '" + name + "': " + value.dump() + " is outside the allowed range " + range_str,
         std::move(data));
  };
  if (approx < static_cast<double>(min) || approx > static_cast<double>(max)) outside();
  const long long number = value.is_number_float() ? static_cast<long long>(approx) : value.get<long long>();
  if (number < min || number > max) outside();
  return number;
}

}  // namespace

std::string unit_from_parameter_name(std::string_view name) {
  // Suffix -> unit. Only unambiguous suffixes: "_nm" (nanometre or newton-metre?) is left out.
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 16> units{{
      {"_mm", "mm"}, {"_um", "µm"}, {"_m", "m"}, {"_hz", "Hz"}, {"_khz", "kHz"}, {"_s", "s"},
      {"_ms", "ms"}, {"_min", "min"}, {"_v", "V"}, {"_mv", "mV"}, {"_a", "A"}, {"_ma", "mA"},
      {"_rad", "rad"}, {"_deg", "deg"}, {"_pct", "%"}, {"_kg", "kg"},
  }};
  for (const auto& [suffix, unit] : units) {
    if (name.size() > suffix.size() && name.substr(name.size() - suffix.size()) == suffix) return std::string(unit);
  }
  return {};
}

double require_number(const json& params, const std::string& name, double min, double max) {
  const json* value = find_parameter(params, name);
  if (value == nullptr) {
    fail(name, "missing required parameter '" + name + "' (a number in " + range_text(name, min, max) + ")",
         json{{"min", min}, {"max", max}, {"unit", unit_from_parameter_name(name)}});
  }
  return checked_number(*value, name, min, max);
}

double optional_number(const json& params, const std::string& name, double fallback, double min, double max) {
  const json* value = find_parameter(params, name);
  return value == nullptr ? fallback : checked_number(*value, name, min, max);
}

std::string require_string(const json& params, const std::string& name) {
  const json* value = find_parameter(params, name);
  if (value == nullptr) fail(name, "missing required parameter '" + name + "' (a non-empty string)");
  if (!value->is_string()) fail(name, "invalid parameter '" + name + "': expected a string, got " + describe_value(*value));
  if (value->get_ref<const std::string&>().empty()) fail(name, "invalid parameter '" + name + "': must not be empty");
  return value->get<std::string>();
}

std::string optional_string(const json& params, const std::string& name, std::string fallback) {
  const json* value = find_parameter(params, name);
  if (value == nullptr) return fallback;
  if (!value->is_string()) fail(name, "invalid parameter '" + name + "': expected a string, got " + describe_value(*value));
  return value->get<std::string>();
}

long long require_integer(const json& params, const std::string& name, long long min, long long max) {
  const json* value = find_parameter(params, name);
  if (value == nullptr) {
    fail(name, "missing required parameter '" + name + "' (a whole number in [" + std::to_string(min) + ", " +
                   std::to_string(max) + "])",
         json{{"min", min}, {"max", max}});
  }
  return checked_integer(*value, name, min, max);
}

long long optional_integer(const json& params, const std::string& name, long long fallback, long long min, long long max) {
  const json* value = find_parameter(params, name);
  return value == nullptr ? fallback : checked_integer(*value, name, min, max);
}

bool optional_bool(const json& params, const std::string& name, bool fallback) {
  const json* value = find_parameter(params, name);
  if (value == nullptr) return fallback;
  if (!value->is_boolean()) fail(name, "invalid parameter '" + name + "': expected true or false, got " + describe_value(*value));
  return value->get<bool>();
}

}  // namespace rheovane::jsonrpc
