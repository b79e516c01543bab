#include "rheovane/sim/instruments/scpi_device.hpp"

#include <cmath>

namespace rheovane::sim::instruments {

namespace scpi = protocols::scpi;

namespace {
constexpr std::size_t error_queue_depth = 20;  // 33500B and DP832 keep about 20
}

void ScpiDevice::push_error(int code, const std::string& message) {
  std::lock_guard lock(mutex_);
  if (errors_.size() >= error_queue_depth) {
    errors_.back() = {-350, "Queue overflow"};
    return;
  }
  errors_.push_back({code, message});
}

void ScpiDevice::inject_error(std::string pattern, int code, std::string message) {
  std::lock_guard lock(mutex_);
  inject_pattern_ = std::move(pattern);
  inject_code_ = code;
  inject_message_ = std::move(message);
}

std::size_t ScpiDevice::queued_errors() const {
  std::lock_guard lock(mutex_);
  return errors_.size();
}

double ScpiDevice::number_param(const scpi::Command& c, std::size_t i, double min_v, double max_v) {
  if (c.params.size() <= i) throw ScpiExecError(-109, "Missing parameter");
  const std::string& p = c.params[i];
  if (scpi::is_keyword(p, "MINimum")) return min_v;
  if (scpi::is_keyword(p, "MAXimum")) return max_v;
  auto v = scpi::parse_number(p);
  if (!v) throw ScpiExecError(-104, "Data type error");
  if (*v < min_v || *v > max_v) throw ScpiExecError(-222, "Data out of range");
  return *v;
}

bool ScpiDevice::bool_param(const scpi::Command& c, std::size_t i) {
  if (c.params.size() <= i) throw ScpiExecError(-109, "Missing parameter");
  auto b = scpi::parse_bool(c.params[i]);
  if (!b) throw ScpiExecError(-224, "Illegal parameter value");
  return *b;
}

bool ScpiDevice::common(const scpi::Command& c, std::string& reply) {
  if (c.header == "*IDN" && c.query) {
    reply = scpi::format_idn(identity_);
  } else if (c.header == "*CLS" && !c.query) {
    std::lock_guard lock(mutex_);
    errors_.clear();
  } else if (c.header == "*RST" && !c.query) {
    reset();
  } else if (c.header == "*OPC") {
    if (c.query) reply = "1";
  } else if (scpi::header_matches("SYSTem:ERRor[:NEXT]", c.header) && c.query) {
    std::lock_guard lock(mutex_);
    if (errors_.empty()) {
      reply = scpi::format_error({0, "No error"});
    } else {
      reply = scpi::format_error(errors_.front());
      errors_.pop_front();
    }
  } else if (scpi::header_matches("SYSTem:COMMunicate:RLSTate", c.header) && !c.query) {
    // Remote/local state: accepted, nothing to model.
  } else {
    return false;
  }
  return true;
}

std::optional<std::string> ScpiDevice::handle_line(std::string_view line) {
  auto program = scpi::parse_program(line);
  if (!program) {
    push_error(-102, "Syntax error");
    return std::nullopt;
  }
  std::string response;
  bool any_reply = false;
  for (const scpi::Command& c : *program) {
    std::string reply;
    try {
      {
        std::unique_lock lock(mutex_);
        if (!inject_pattern_.empty() && scpi::header_matches(inject_pattern_, c.header)) {
          int code = inject_code_;
          std::string msg = inject_message_;
          lock.unlock();
          throw ScpiExecError(code, msg);
        }
      }
      bool known = common(c, reply) || execute(c, reply);
      if (!known) {
        push_error(-113, "Undefined header");
        continue;
      }
    } catch (const ScpiExecError& e) {
      push_error(e.code, e.what());
      continue;
    }
    if (c.query) {
      if (any_reply) response += ';';
      response += reply;
      any_reply = true;
    }
  }
  if (!any_reply) return std::nullopt;
  return response;
}

}  // namespace rheovane::sim::instruments
