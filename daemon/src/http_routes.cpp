// HTTP routing for rheovaned: POST /rpc goes to the JSON-RPC dispatcher; everything else gets a
// status and a one-line text that says where the API is.
#include "http_routes.hpp"

#include <algorithm>
#include <cctype>
#include <string_view>

namespace rheovane::daemon::http_routes {
namespace {

std::string path_of(const std::string& target) { return target.substr(0, target.find_first_of("?#")); }

bool is_json_content_type(std::string_view content_type) {
  // "application/json", optionally with parameters ("; charset=utf-8"), case-insensitive.
  const auto media = content_type.substr(0, content_type.find(';'));
  std::string lowered;
  for (char c : media) {
    if (!std::isspace(static_cast<unsigned char>(c))) lowered += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return lowered == "application/json";
}

Reply text(unsigned status, std::string body) {
  Reply reply;
  reply.status = status;
  reply.body = std::move(body) + "\n";
  return reply;
}

std::string where_the_api_is() {
  return std::string("the JSON-RPC 2.0 API is POST ") + rpc_path +
         " (Content-Type: application/json) and WebSocket " + websocket_path + "; call rpc.discover for the methods";
}

Reply index_page(const jsonrpc::Dispatcher& dispatcher) {
  const auto info = dispatcher.openrpc_document().at("info");
  return text(200, info.at("title").get<std::string>() + " " + info.at("version").get<std::string>() + ": " +
                       where_the_api_is() + ".\nExample: curl -s -H 'Content-Type: application/json' -d " +
                       "'{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"rpc.discover\"}' http://<host>:<port>" + rpc_path);
}

Reply rpc_call(const Request& request, const jsonrpc::Dispatcher& dispatcher, const jsonrpc::CallContext& ctx) {
  if (!is_json_content_type(request.content_type)) {
    return text(415, "415 Unsupported Media Type: " + std::string(rpc_path) +
                         " takes a JSON-RPC 2.0 body with 'Content-Type: application/json' (got '" + request.content_type +
                         "')");
  }
  auto response = dispatcher.handle(request.body, ctx);
  if (!response) {
    Reply reply;  // a notification (or a batch of them): the spec says nothing is sent back
    reply.status = 204;
    reply.content_type.clear();
    return reply;
  }
  Reply reply;
  reply.content_type = "application/json";
  reply.body = std::move(*response);
  return reply;
}

}  // namespace

Reply route(const Request& request, const jsonrpc::Dispatcher& dispatcher, const jsonrpc::CallContext& ctx) {
  const auto path = path_of(request.target);
  if (path == rpc_path) {
    if (request.method == "POST") return rpc_call(request, dispatcher, ctx);
    auto reply = text(405, "405 Method Not Allowed: " + std::string(rpc_path) + " accepts POST only; " + where_the_api_is());
    reply.allow = "POST";
    return reply;
  }
  if (path == websocket_path) {
    return text(426, "426 Upgrade Required: " + std::string(websocket_path) +
                         " is a WebSocket endpoint (send 'Connection: Upgrade', 'Upgrade: websocket'); " + where_the_api_is());
  }
  if (path == "/" || path == "/index.txt") {
    if (request.method == "GET") return index_page(dispatcher);
    auto reply = text(405, "405 Method Not Allowed: / is a GET page; " + where_the_api_is());
    reply.allow = "GET";
    return reply;
  }
  return text(404, "404 Not Found: no resource at '" + path + "'; " + where_the_api_is());
}

Reply payload_too_large(std::size_t body_limit) {
  return text(413, "413 Payload Too Large: request bodies are limited to " + std::to_string(body_limit) +
                       " bytes; split the batch into smaller requests");
}

Reply bad_http_request(const std::string& what) { return text(400, "400 Bad Request: " + what); }

namespace {

std::string lowered(std::string_view text) {
  std::string out;
  for (char c : text) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string without_trailing_slash(std::string text) {
  while (!text.empty() && text.back() == '/') text.pop_back();
  return text;
}

}  // namespace

bool origin_allowed(std::string_view origin, std::uint16_t port, const std::vector<std::string>& allowed) {
  if (origin.empty()) return true;
  const std::string presented = without_trailing_slash(lowered(origin));
  const std::string suffix = ":" + std::to_string(port);
  for (const char* scheme : {"http://", "https://"}) {
    for (const char* host : {"127.0.0.1", "localhost", "[::1]"}) {
      if (presented == std::string(scheme) + host + suffix) return true;
    }
  }
  return std::any_of(allowed.begin(), allowed.end(),
                     [&](const std::string& a) { return without_trailing_slash(lowered(a)) == presented; });
}

std::string bearer_token(std::string_view authorization) {
  constexpr std::string_view scheme = "bearer ";
  if (authorization.size() <= scheme.size() || lowered(authorization.substr(0, scheme.size())) != scheme) return "";
  auto token = authorization.substr(scheme.size());
  while (!token.empty() && (token.front() == ' ' || token.front() == '\t')) token.remove_prefix(1);
  while (!token.empty() && (token.back() == ' ' || token.back() == '\t')) token.remove_suffix(1);
  return std::string(token);
}

bool is_safety_request(std::string_view body) {
  constexpr std::size_t small = 4096;
  if (body.size() > small) return false;
  for (std::string_view method : {"\"sweep.abort\"", "\"sweep.pause\"", "\"rig.reset\""}) {
    if (body.find(method) != std::string_view::npos) return true;
  }
  return false;
}

std::string_view peek_method(std::string_view body) {
  constexpr std::size_t small = 4096;
  if (body.size() > small) return {};
  const auto key = body.find("\"method\"");
  if (key == std::string_view::npos) return {};
  auto rest = body.substr(key + 8);
  const auto open = rest.find_first_not_of(" \t\r\n:");
  if (open == std::string_view::npos || rest[open] != '"' || rest.substr(0, open).find(':') == std::string_view::npos) return {};
  rest.remove_prefix(open + 1);
  const auto close = rest.find_first_of("\"\\");
  if (close == std::string_view::npos || rest[close] != '"') return {};
  return rest.substr(0, close);
}

bool is_quick_read(std::string_view body) {
  const auto first = body.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos || body[first] != '{') return false;  // a batch is not quick
  const auto method = peek_method(body);
  return method == "rig.status" || method == "sweep.status" || method == "live.status";
}

bool is_memory_read(std::string_view body) {
  constexpr std::size_t small = 512;
  if (body.size() > small || body.find('\\') != std::string_view::npos) return false;
  const auto first = body.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos || body[first] != '{') return false;
  const auto key = body.find("\"method\"");
  if (key == std::string_view::npos || body.find("\"method\"", key + 1) != std::string_view::npos) return false;
  const auto method = peek_method(body);
  return method == "rig.status" || method == "live.status";
}

bool is_api_target(std::string_view target) {
  const auto path = path_of(std::string(target));
  return path == rpc_path || path == websocket_path;
}

std::string too_many_connections_response(const std::string& limit) {
  const std::string body = "503 Service Unavailable: too many open connections ([server] " + limit +
                           "); close idle connections and retry\n";
  return "HTTP/1.1 503 Service Unavailable\r\nServer: rheovaned\r\nRetry-After: 1\r\n"
         "Content-Type: text/plain; charset=utf-8\r\nConnection: close\r\nContent-Length: " +
         std::to_string(body.size()) + "\r\n\r\n" + body;
}

Reply forbidden_origin(std::string_view origin) {
  return text(403, "403 Forbidden: requests from the web page at Origin '" + std::string(origin) +
                       "' are refused (a page in a browser must not drive the rig); if that page is yours, add its "
                       "origin to [server] allowed_origins");
}

Reply unauthorized(bool token_given) {
  auto reply = text(401, std::string("401 Unauthorized: ") +
                             (token_given ? "the token is not one this daemon accepts (revoked, or mistyped); "
                                          : "this daemon needs a token; ") +
                             "send 'Authorization: Bearer TOKEN'. The local operator token is in the file rheovaned "
                             "printed at start (rheovane reads it by itself); elsewhere use rheovane --token or "
                             "RHEOVANE_TOKEN, and ask an admin for one with 'rheovaned token add NAME --role ROLE'");
  reply.www_authenticate = "Bearer realm=\"rheovaned\"";
  return reply;
}

Reply too_many_requests(double rate_per_s) {
  auto reply = text(429, "429 Too Many Requests: this connection sent more than " + std::to_string(static_cast<long>(rate_per_s)) +
                             " requests per second ([server] rate_per_s); slow down, or send calls as a batch");
  reply.retry_after = "1";
  return reply;
}

Reply overloaded(const std::string& what) {
  auto reply = text(503, "503 Service Unavailable: " + what + "; retry in a moment");
  reply.retry_after = "1";
  return reply;
}

}  // namespace rheovane::daemon::http_routes
