#pragma once
// What the daemon's HTTP side answers, as a pure function of the request (method, path, content
// type, body): no Beast types, no sockets, so the routing is testable without a server and the
// Beast session only moves bytes.
#include <optional>
#include <string>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon::http_routes {

struct Request {
  std::string method;        // "GET", "POST", ...
  std::string target;        // "/rpc", "/?x=1"
  std::string content_type;  // the Content-Type header, verbatim (may be empty)
  std::string body;
};

struct Reply {
  unsigned status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
  std::string allow;  // for 405: the Allow header
};

// Paths, in one place, so the server, the clients and the text page agree.
inline constexpr const char* rpc_path = "/rpc";
inline constexpr const char* websocket_path = "/ws";

Reply route(const Request& request, const jsonrpc::Dispatcher& dispatcher, const jsonrpc::CallContext& ctx);

// For requests rejected before routing (the Beast parser's limits): a text reply with a hint.
Reply payload_too_large(std::size_t body_limit);
Reply bad_http_request(const std::string& what);

}  // namespace rheovane::daemon::http_routes
