// JSON-RPC 2.0 dispatcher: validates envelopes, routes to handlers, maps every failure to the
// spec's error codes. Pure (text in, text out) so the transports stay thin and this is testable
// with raw strings.
#include "rheovane/protocols/jsonrpc.hpp"

#include <exception>
#include <stdexcept>
#include <utility>

namespace rheovane::jsonrpc {
namespace {

constexpr std::string_view reserved_prefix = "rpc.";
constexpr const char* discover_method = "rpc.discover";

bool is_reserved(std::string_view method) { return method.substr(0, reserved_prefix.size()) == reserved_prefix; }

// The spec allows String, Number or Null ids; anything else makes the request invalid.
bool is_valid_id(const json& id) { return id.is_string() || id.is_number() || id.is_null(); }

std::string describe_type(const json& value) {
  if (value.is_null()) return "null";
  if (value.is_boolean()) return "a boolean";
  if (value.is_number()) return "a number";
  if (value.is_string()) return "a string";
  if (value.is_array()) return "an array";
  return "an object";
}

json success_response(json result, json id) {
  return json{{"jsonrpc", "2.0"}, {"result", std::move(result)}, {"id", std::move(id)}};
}

// Returns an error message when the envelope is not a valid Request object, nullopt otherwise.
std::optional<std::string> envelope_problem(const json& request) {
  if (!request.is_object()) {
    return "invalid request: expected a JSON-RPC 2.0 request object, got " + describe_type(request);
  }
  const auto version = request.find("jsonrpc");
  if (version == request.end()) return "invalid request: missing member \"jsonrpc\": \"2.0\"";
  if (*version != "2.0") return "invalid request: member \"jsonrpc\" must be the string \"2.0\", got " + version->dump();
  const auto method = request.find("method");
  if (method == request.end()) return "invalid request: missing member \"method\" (a string)";
  if (!method->is_string()) return "invalid request: member \"method\" must be a string, got " + describe_type(*method);
  const auto params = request.find("params");
  if (params != request.end() && !params->is_array() && !params->is_object()) {
    return "invalid request: member \"params\" must be an array or an object, got " + describe_type(*params);
  }
  const auto id = request.find("id");
  if (id != request.end() && !is_valid_id(*id)) {
    return "invalid request: member \"id\" must be a string, a number or null, got " + describe_type(*id);
  }
  return std::nullopt;
}

// The id to echo in an error for an invalid request: its own when that id is usable, else null.
json id_for_error(const json& request) {
  if (!request.is_object()) return nullptr;
  const auto id = request.find("id");
  if (id == request.end() || !is_valid_id(*id)) return nullptr;
  return *id;
}

std::string dump_safely(const json& response) {
  // Handlers may return strings that are not valid UTF-8 (e.g. raw instrument replies);
  // replacing bad bytes beats failing the whole response.
  return response.dump(-1, ' ', false, json::error_handler_t::replace);
}

json result_descriptor(const std::string& method, const json& documented) {
  if (documented.is_object() && !documented.empty()) return documented;
  // OpenRPC 1.2.6 requires a result descriptor; say honestly that it is undocumented.
  return json{{"name", method + ".result"}, {"schema", json::object()}};
}

}  // namespace

json make_error_response(int code, const std::string& message, json id, json data) {
  json error{{"code", code}, {"message", message}};
  if (!data.is_null()) error["data"] = std::move(data);
  return json{{"jsonrpc", "2.0"}, {"error", std::move(error)}, {"id", std::move(id)}};
}

json make_notification(const std::string& method, json params) {
  json message{{"jsonrpc", "2.0"}, {"method", method}};
  if (!params.is_null()) message["params"] = std::move(params);
  return message;
}

json make_request(const std::string& method, json params, json id) {
  json message = make_notification(method, std::move(params));
  message["id"] = std::move(id);
  return message;
}

Dispatcher::Dispatcher(std::string service_title, std::string service_version, DispatcherLimits limits)
    : title_(std::move(service_title)), version_(std::move(service_version)), limits_(limits) {
  // rpc.discover is answered by handle_one() itself, so copies and moves of the dispatcher never
  // hold a handler pointing at another instance. The entry documents it and reserves the name.
  methods_.emplace(discover_method,
                   Entry{nullptr, MethodDoc{"Returns the OpenRPC 1.2.6 document describing every method of this service",
                                            json::array(),
                                            json{{"name", "OpenRPC document"}, {"schema", {{"type", "object"}}}}}});
}

void Dispatcher::add(const std::string& method, Handler handler, MethodDoc doc) {
  if (method.empty()) throw std::invalid_argument("jsonrpc::Dispatcher::add: the method name is empty");
  if (is_reserved(method)) {
    throw std::invalid_argument("jsonrpc::Dispatcher::add: '" + method +
                                "' uses the prefix 'rpc.', which JSON-RPC 2.0 reserves for the dispatcher itself");
  }
  if (!handler) throw std::invalid_argument("jsonrpc::Dispatcher::add: '" + method + "' has no handler");
  if (!doc.params.is_array()) {
    throw std::invalid_argument("jsonrpc::Dispatcher::add: '" + method +
                                "' MethodDoc::params must be an array of OpenRPC content descriptors");
  }
  const bool inserted = methods_.emplace(method, Entry{std::move(handler), std::move(doc)}).second;
  if (!inserted) throw std::invalid_argument("jsonrpc::Dispatcher::add: '" + method + "' is already registered");
}

std::optional<std::string> Dispatcher::handle(std::string_view request_text, const CallContext& ctx) const {
  // Whatever happens below, the transport gets a reply, never an exception (it would close the
  // connection with no answer, or worse).
  try {
    return handle_text(request_text, ctx);
  } catch (const std::exception& e) {
    return dump_safely(make_error_response(code::internal_error, std::string("internal error: ") + e.what()));
  } catch (...) {
    return dump_safely(make_error_response(code::internal_error, "internal error: an exception of unknown type"));
  }
}

std::optional<std::string> Dispatcher::handle_text(std::string_view request_text, const CallContext& ctx) const {
  if (auto problem = nesting_problem(request_text, limits_.max_depth)) {
    return dump_safely(make_error_response(code::invalid_request, *problem,
                                           nullptr, json{{"limit", "rpc_max_depth"}, {"value", limits_.max_depth}}));
  }
  json request;
  try {
    request = json::parse(request_text);
  } catch (const json::parse_error& e) {
    return dump_safely(make_error_response(code::parse_error, std::string("parse error: the request is not valid JSON (") +
                                                                  e.what() + ")"));
  } catch (const json::exception& e) {
    // out_of_range.406: a number such as 1e400 that no double holds.
    return dump_safely(make_error_response(code::parse_error, std::string("parse error: the request holds a value this server "
                                                                          "cannot represent (") + e.what() + ")"));
  }
  auto response = handle_json(request, ctx);
  if (!response) return std::nullopt;
  std::string text = dump_safely(*response);
  if (text.size() > limits_.max_reply_bytes) {
    const json id = response->is_object() && response->contains("id") ? response->at("id") : json(nullptr);
    return dump_safely(make_error_response(
        code::invalid_request,
        "the reply would be " + std::to_string(text.size()) + " bytes, above the limit of " +
            std::to_string(limits_.max_reply_bytes) + " ([server] rpc_max_reply_bytes): ask for less, or split the batch",
        id, json{{"limit", "rpc_max_reply_bytes"}, {"value", limits_.max_reply_bytes}}));
  }
  return text;
}

std::optional<json> Dispatcher::handle_json(const json& request, const CallContext& ctx) const {
  if (!request.is_array()) return handle_one(request, ctx);
  if (request.empty()) {
    return make_error_response(code::invalid_request, "invalid request: an empty batch (the array must hold at least one request)");
  }
  if (request.size() > limits_.max_batch) {
    return make_error_response(code::invalid_request,
                               "invalid request: a batch of " + std::to_string(request.size()) + " requests, above the limit of " +
                                   std::to_string(limits_.max_batch) + " ([server] rpc_max_batch): split it into smaller batches",
                               nullptr, json{{"limit", "rpc_max_batch"}, {"value", limits_.max_batch}});
  }
  json responses = json::array();
  for (const auto& entry : request) {
    if (auto response = handle_one(entry, ctx)) responses.push_back(std::move(*response));
  }
  // A batch of notifications only gets no reply at all (not an empty array).
  if (responses.empty()) return std::nullopt;
  return responses;
}

std::optional<json> Dispatcher::handle_one(const json& request, const CallContext& ctx) const {
  if (auto problem = envelope_problem(request)) {
    // An invalid request is always answered: we cannot tell whether it meant to be a notification.
    return make_error_response(code::invalid_request, *problem, id_for_error(request));
  }
  const bool is_notification = !request.contains("id");
  const json id = is_notification ? json(nullptr) : request.at("id");
  const auto& method = request.at("method").get_ref<const std::string&>();
  const auto reply_error = [&](int error_code, const std::string& message, json data = nullptr) -> std::optional<json> {
    if (is_notification) return std::nullopt;
    return make_error_response(error_code, message, id, std::move(data));
  };

  const auto entry = methods_.find(method);
  if (entry == methods_.end()) {
    return reply_error(code::method_not_found, "method not found: '" + method + "' (call rpc.discover for the list of methods)");
  }
  const json params = request.contains("params") ? request.at("params") : json::object();
  json result;
  try {
    result = invoke(method, entry->second, params, ctx);
  } catch (const RpcError& e) {
    return reply_error(e.code(), e.what(), e.data());
  }
  if (is_notification) return std::nullopt;
  return success_response(std::move(result), id);
}

// The authorizer, the handler and the observer around one call; every failure leaves as RpcError.
json Dispatcher::invoke(const std::string& method, const Entry& entry, const json& params, const CallContext& ctx) const {
  const auto observe = [&](const CallOutcome& outcome) {
    if (observer_) observer_(method, params, ctx, outcome);
  };
  try {
    if (authorizer_) authorizer_(method, ctx);
    check_parameter_names(method, entry.doc, params);
    json result = entry.handler ? entry.handler(params, ctx) : openrpc_document();
    observe({});
    return result;
  } catch (const RpcError& e) {
    observe({false, e.code(), e.what()});
    throw;
  } catch (const std::exception& e) {
    const std::string message = std::string("internal error in '") + method + "': " + e.what();
    observe({false, code::internal_error, message});
    throw RpcError(code::internal_error, message);
  } catch (...) {
    const std::string message = "internal error in '" + method + "': an exception of unknown type";
    observe({false, code::internal_error, message});
    throw RpcError(code::internal_error, message);
  }
}

json Dispatcher::openrpc_document() const {
  json methods = json::array();
  for (const auto& [name, entry] : methods_) {
    if (name == discover_method) continue;  // OpenRPC documents describe the service's own methods
    methods.push_back(json{{"name", name},
                           {"summary", entry.doc.summary},
                           {"paramStructure", "by-name"},
                           {"params", entry.doc.params},
                           {"result", result_descriptor(name, entry.doc.result)}});
  }
  return json{{"openrpc", "1.2.6"}, {"info", {{"title", title_}, {"version", version_}}}, {"methods", std::move(methods)}};
}

}  // namespace rheovane::jsonrpc
