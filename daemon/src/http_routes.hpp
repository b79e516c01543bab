#pragma once
// What the daemon's HTTP side answers, as a pure function of the request (method, path, content
// type, body): no Beast types, no sockets, so the routing is testable without a server and the
// Beast session only moves bytes.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "rheovane/protocols/jsonrpc.hpp"
#include "static_files.hpp"

namespace rheovane::daemon::http_routes {

struct Request {
  std::string method;        // "GET", "POST", ...
  std::string target;        // "/rpc", "/?x=1"
  std::string content_type;  // the Content-Type header, verbatim (may be empty)
  std::string body;
  std::string accept;         // the Accept header (may be empty): text/plain asks for the text page
  std::string if_none_match;  // the If-None-Match header: a static file's ETag answers 304
};

struct Reply {
  unsigned status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
  std::string allow;  // for 405: the Allow header
  std::string www_authenticate;  // for 401: the WWW-Authenticate header
  std::string retry_after;       // for 429 and 503: the Retry-After header, seconds
  // Any other headers (ETag, Cache-Control, Content-Disposition, X-Content-Type-Options), in order.
  std::vector<std::pair<std::string, std::string>> headers;
};

// Paths, in one place, so the server, the clients and the text page agree.
inline constexpr const char* rpc_path = "/rpc";
inline constexpr const char* websocket_path = "/ws";
// GET /runs/ID.h5 (the run file) and /runs/ID.csv (its points): the same token and role as run.get.
inline constexpr const char* runs_prefix = "/runs/";
// The WebSocket subprotocol a browser offers with its token ("bearer.TOKEN" beside it), since a
// page cannot set Authorization on the handshake; the daemon answers with this one, never the token.
inline constexpr const char* websocket_protocol = "rheovane.v1";
inline constexpr const char* websocket_token_prefix = "bearer.";

// GET / is the dashboard (from `files`), or the text page when the files are missing or the
// client asks for text/plain; other GET paths are the dashboard's files.
Reply route(const Request& request, const jsonrpc::Dispatcher& dispatcher, const jsonrpc::CallContext& ctx,
            const StaticFiles& files);
// Without the dashboard's files (the text page at /).
Reply route(const Request& request, const jsonrpc::Dispatcher& dispatcher, const jsonrpc::CallContext& ctx);

// For requests rejected before routing (the Beast parser's limits): a text reply with a hint.
Reply payload_too_large(std::size_t body_limit);
Reply bad_http_request(const std::string& what);

// --- access decisions, before routing (pure, so the tests need no server) ---

// True when a browser's Origin may talk to the daemon: no Origin at all (not a browser: judged
// by the token alone), the daemon's own (http(s)://127.0.0.1:PORT, localhost, [::1]), or one
// of `allowed` (compared exactly, case-insensitively, without a trailing slash).
bool origin_allowed(std::string_view origin, std::uint16_t port, const std::vector<std::string>& allowed);
// The token of "Authorization: Bearer TOKEN" (scheme case-insensitive); "" when absent or other.
std::string bearer_token(std::string_view authorization);
// True for a small request naming a safety method (sweep.abort, sweep.pause, rig.reset): it goes
// to the priority lane. A textual test, so it costs no parse; a false positive only puts one
// small request on the short lane, a batch (over 4 KiB) never goes there.
bool is_safety_request(std::string_view body);
// True for a small single request (not a batch) of a read that answers from memory, never
// waiting on an instrument or the disk (rig.status, sweep.status, live.status): the quick lane.
bool is_quick_read(std::string_view body);
// True for a single request of a read whose answer is a bounded copy of memory (rig.status,
// live.status: a few mutex-guarded fields, well under a millisecond): it is answered on the I/O
// thread that read it, with no hop to a worker and back (two thread wake-ups, most of its p99
// under load). Stricter than is_quick_read, because a misjudged request would run a handler that
// may block on the I/O thread: at most 512 bytes, no backslash (no escaped key can spell a second
// "method"), and the text "method" exactly once.
bool is_memory_read(std::string_view body);
// The "method" of a small request (4 KiB at most), without parsing it: for the request-timing log
// and the lanes. Empty when there is none, the body is larger, or the name holds an escape.
std::string_view peek_method(std::string_view body);

// /rpc, /ws and /runs/... (query ignored): the paths that need an allowed Origin and a token.
bool is_api_target(std::string_view target);
// The token a browser put in Sec-WebSocket-Protocol ("rheovane.v1, bearer.TOKEN"); "" when none.
std::string websocket_protocol_token(std::string_view protocols);
// True when the Sec-WebSocket-Protocol list offers rheovane.v1 (the handshake then selects it).
bool offers_websocket_protocol(std::string_view protocols);

Reply forbidden_origin(std::string_view origin);
// The whole HTTP/1.1 503 response (status line to body) for a connection over a limit, written
// raw by the listener before it closes the socket; `limit` names the config key and its value.
std::string too_many_connections_response(const std::string& limit);
Reply unauthorized(bool token_given);
Reply too_many_requests(double rate_per_s);
Reply overloaded(const std::string& what);

}  // namespace rheovane::daemon::http_routes
