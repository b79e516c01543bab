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

}  // namespace rheovane::daemon::http_routes
