#pragma once
// JSON-RPC 2.0 core: request text in, response text out. No sockets: HTTP and WebSocket
// sessions hand their bodies to Dispatcher::handle() and send back what it returns.
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace rheovane::jsonrpc {

using json = nlohmann::json;

namespace code {
constexpr int parse_error = -32700;
constexpr int invalid_request = -32600;
constexpr int method_not_found = -32601;
constexpr int invalid_params = -32602;
constexpr int internal_error = -32603;
// Application errors, -32000..-32099.
constexpr int busy = -32000;          // e.g. a sweep is already running
constexpr int not_found = -32001;     // e.g. unknown run id
constexpr int hardware = -32002;      // reserved, never sent: no request waits on an instrument (README)
constexpr int not_running = -32003;   // e.g. abort with no sweep running
constexpr int unauthenticated = -32004;  // no token, or a token the daemon does not know
constexpr int forbidden = -32005;        // the token's role may not call this method
constexpr int rate_limited = -32006;     // the connection sent requests faster than allowed
constexpr int overloaded = -32007;       // the daemon's request queue is full: retry later
}  // namespace code

// Thrown by handlers; the dispatcher turns it into an error response.
class RpcError : public std::runtime_error {
 public:
  RpcError(int code, std::string message, json data = nullptr)
      : std::runtime_error(message), code_(code), data_(std::move(data)) {}
  [[nodiscard]] int code() const { return code_; }
  [[nodiscard]] const json& data() const { return data_; }

 private:
  int code_;
  json data_;
};

// Who is calling: recorded in run metadata ("who asked over which connection").
struct CallContext {
  std::string transport = "in-process";  // "http", "websocket", "in-process"
  std::string peer;                      // "127.0.0.1:53012"
  std::string principal;                 // token name that authenticated the call; "" when none
  std::string role;                      // "observer" | "operator" | "admin" | "" (none)
};

// How one call ended, for the observer (the audit trail): ok, or the error it was answered with.
struct CallOutcome {
  bool ok = true;
  int code = 0;          // the JSON-RPC error code when !ok
  std::string message;   // the error message when !ok
};

// An OpenRPC description of one method, for rpc.discover. The names in `params` are also the
// only parameters the dispatcher lets through: any other is refused with -32602 before the handler
// runs (a typo such as 'dwel_s' must not silently run with a default).
struct MethodDoc {
  std::string summary;
  json params = json::array();  // OpenRPC ContentDescriptor objects
  json result = json::object();
  bool open_params = false;     // true: free-form params, passed to the handler unchecked
};

// What one request body may cost the dispatcher. Each limit refuses with a JSON-RPC error that
// names it and its config key ([server] rpc_max_depth, rpc_max_batch, rpc_max_reply_bytes).
struct DispatcherLimits {
  // Nesting of arrays and objects, counted before parsing: deep nesting cannot reach a recursion
  // (parse, copy, dump, destroy) that would exhaust the stack. The API needs about 4.
  std::size_t max_depth = 64;
  // Requests in one batch: each is answered, so this bounds the work and the reply of one body.
  std::size_t max_batch = 10000;
  // Bytes of one reply (a batch's replies together); above it the whole reply is one error.
  std::size_t max_reply_bytes = 32u << 20;
};

using Handler = std::function<json(const json& params, const CallContext& ctx)>;

class Dispatcher {
 public:
  Dispatcher(std::string service_title, std::string service_version, DispatcherLimits limits = {});

  void set_limits(DispatcherLimits limits) { limits_ = limits; }
  [[nodiscard]] const DispatcherLimits& limits() const { return limits_; }

  void add(const std::string& method, Handler handler, MethodDoc doc = {});

  // One request, notification or batch. Returns the response text, or nullopt when the spec
  // says no reply is sent (a notification, or a batch of notifications only). Never throws:
  // text that is not JSON, too deep, out of range (1e400) or over a limit gets an error reply.
  std::optional<std::string> handle(std::string_view request_text, const CallContext& ctx = {}) const;
  std::optional<json> handle_json(const json& request, const CallContext& ctx = {}) const;

  // Called before every handler (rpc.discover included) with the method and the caller; throws
  // RpcError (code::unauthenticated, code::forbidden) to refuse the call. None by default.
  using Authorizer = std::function<void(const std::string& method, const CallContext& ctx)>;
  void set_authorizer(Authorizer authorizer) { authorizer_ = std::move(authorizer); }
  // Called once per call to a registered method after it was refused or handled, with its
  // params and how it ended (the audit trail). Must not throw. None by default.
  using Observer = std::function<void(const std::string& method, const json& params, const CallContext& ctx,
                                      const CallOutcome& outcome)>;
  void set_observer(Observer observer) { observer_ = std::move(observer); }

  // The OpenRPC document served by rpc.discover (registered by the constructor).
  [[nodiscard]] json openrpc_document() const;

 private:
  struct Entry {
    Handler handler;
    MethodDoc doc;
  };
  std::optional<json> handle_one(const json& request, const CallContext& ctx) const;
  std::optional<std::string> handle_text(std::string_view request_text, const CallContext& ctx) const;
  json invoke(const std::string& method, const Entry& entry, const json& params, const CallContext& ctx) const;

  std::string title_;
  std::string version_;
  DispatcherLimits limits_;
  std::map<std::string, Entry> methods_;
  Authorizer authorizer_;
  Observer observer_;
};

// Builders for messages the server pushes and clients send.
json make_notification(const std::string& method, json params);
json make_request(const std::string& method, json params, json id);

// Parameter helpers: throw RpcError(invalid_params) with a message that names the parameter,
// what was wrong and the allowed range.
double require_number(const json& params, const std::string& name, double min, double max);
double optional_number(const json& params, const std::string& name, double fallback, double min, double max);
std::string require_string(const json& params, const std::string& name);
std::string optional_string(const json& params, const std::string& name, std::string fallback);

// Whole numbers (counts, repeats): a JSON number with no fractional part, within [min, max].
long long require_integer(const json& params, const std::string& name, long long min, long long max);
long long optional_integer(const json& params, const std::string& name, long long fallback, long long min,
                           long long max);
bool optional_bool(const json& params, const std::string& name, bool fallback);

// The unit the parameter helpers print after a range, taken from the name's suffix
// ("amplitude_mm" -> "mm", "frequency_hz" -> "Hz"); empty when the suffix names no unit.
std::string unit_from_parameter_name(std::string_view name);

// The first nesting level above `max_depth` in JSON text (arrays and objects, outside strings),
// as a message naming the limit; nullopt when the text stays within it. Linear, no recursion.
std::optional<std::string> nesting_problem(std::string_view text, std::size_t max_depth);

// Refuses (RpcError -32602) a parameter not named in `doc.params`, naming it and the closest
// documented name; positional (array) params are refused for methods documented by name.
void check_parameter_names(const std::string& method, const MethodDoc& doc, const json& params);

// A complete error response, for transports that must answer without a dispatcher
// (e.g. an oversize WebSocket message). id null when the request's id is unknown.
json make_error_response(int code, const std::string& message, json id = nullptr, json data = nullptr);

}  // namespace rheovane::jsonrpc
