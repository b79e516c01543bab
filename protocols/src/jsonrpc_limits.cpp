// The dispatcher's input checks that run before any handler: the nesting pre-scan (so no text
// can drive a recursion deep enough to exhaust the stack) and the strict parameter names (so a
// typo is refused with the name it probably meant instead of running with a default).
#include <string>
#include <vector>

#include "rheovane/keys/closest.hpp"
#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::jsonrpc {
namespace {

std::vector<std::string> documented_names(const MethodDoc& doc) {
  std::vector<std::string> names;
  for (const auto& descriptor : doc.params) {
    if (descriptor.is_object() && descriptor.contains("name") && descriptor.at("name").is_string()) {
      names.push_back(descriptor.at("name").get<std::string>());
    }
  }
  return names;
}

std::string quoted_list(const std::vector<std::string>& names) {
  std::string text;
  for (const auto& n : names) text += (text.empty() ? "'" : ", '") + n + "'";
  return text;
}

// A hostile key may be megabytes long; the message quotes only its start.
std::string shortened(const std::string& name) { return name.size() <= 80 ? name : name.substr(0, 77) + "..."; }

}  // namespace

std::optional<std::string> nesting_problem(std::string_view text, std::size_t max_depth) {
  std::size_t depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      // Inside a string only an unescaped quote matters; an escape hides the next byte (\u's
      // hex digits can never be a quote or a bracket).
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) {
        return "invalid request: arrays and objects nested deeper than " + std::to_string(max_depth) +
               " levels (at byte " + std::to_string(i) + "); the limit is [server] rpc_max_depth";
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return std::nullopt;
}

void check_parameter_names(const std::string& method, const MethodDoc& doc, const json& params) {
  if (doc.open_params) return;
  const auto names = documented_names(doc);
  if (params.is_array()) {
    if (params.empty()) return;
    const std::string known = names.empty() ? "it takes no parameters" : "its parameters are " + quoted_list(names);
    throw RpcError(code::invalid_params, "invalid params: '" + method + "' takes named parameters (an object); " + known,
                   json{{"known", names}});
  }
  if (!params.is_object()) return;  // the envelope check has already refused other types
  for (const auto& [key, value] : params.items()) {
    if (std::find(names.begin(), names.end(), key) != names.end()) continue;
    std::string message = "unknown parameter '" + shortened(key) + "' for '" + method + "'";
    if (names.empty()) {
      message += ": it takes no parameters";
    } else if (const auto hint = keys::did_you_mean(key, names); !hint.empty()) {
      message += hint;
    } else {
      message += "; its parameters are " + quoted_list(names);
    }
    throw RpcError(code::invalid_params, message, json{{"parameter", shortened(key)}, {"known", names}});
  }
}

}  // namespace rheovane::jsonrpc
