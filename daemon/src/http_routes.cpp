// HTTP routing for rheovaned: POST /rpc goes to the JSON-RPC dispatcher, GET / and the paths
// below it are the dashboard's files, GET /runs/ID.h5|csv a run's file; everything else gets a
// status and a one-line text that says where the API is.
#include "http_routes.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string_view>

#include <fmt/format.h>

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

Reply index_page(const jsonrpc::Dispatcher& dispatcher, const StaticFiles& files) {
  const auto info = dispatcher.openrpc_document().at("info");
  std::string dashboard;
  if (files.available()) {
    dashboard = "\nThe dashboard is this page in a browser (files in " + files.root()->string() + ").";
  } else {
    dashboard = "\nThe dashboard's files were not found; looked in:";
    for (const auto& dir : files.candidates()) dashboard += " " + dir.string();
    dashboard += " (build the 'rheovane_web' target, or set RHEOVANE_WEB_DIR to a directory with index.html).";
  }
  return text(200, info.at("title").get<std::string>() + " " + info.at("version").get<std::string>() + ": " +
                       where_the_api_is() + ".\nExample: curl -s -H 'Content-Type: application/json' -d " +
                       "'{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"rpc.discover\"}' http://<host>:<port>" + rpc_path +
                       dashboard);
}

// Accept: text/plain without text/html (curl -H 'Accept: text/plain', scripts) gets the text page.
bool wants_text(std::string_view accept) {
  const std::string a = [&] {
    std::string out;
    for (char c : accept) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
  }();
  return a.find("text/plain") != std::string::npos && a.find("text/html") == std::string::npos;
}

Reply static_file(const Request& request, const std::string& path, const StaticFiles& files) {
  const auto found = files.lookup(path);
  if (found.lookup == StaticFiles::Lookup::refused) {
    return text(400, "400 Bad Request: the path '" + path + "' holds " + found.reason +
                         "; the dashboard's files are named by plain paths below /");
  }
  if (found.lookup == StaticFiles::Lookup::not_found) {
    return text(404, "404 Not Found: no resource at '" + path + "'; the dashboard is at /, and " + where_the_api_is());
  }
  Reply reply;
  reply.headers = {{"ETag", found.file.etag},
                   {"Cache-Control", found.file.cache_control},
                   {"X-Content-Type-Options", "nosniff"}};
  if (!request.if_none_match.empty() && request.if_none_match.find(found.file.etag) != std::string::npos) {
    reply.status = 304;
    reply.content_type.clear();
    return reply;
  }
  reply.content_type = found.file.content_type;
  reply.body = found.file.body;
  return reply;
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

// A run id as the run store makes them (run-YYYYMMDD-HHMMSS-N) or a file stem: letters, digits,
// '-', '_' and '.', not leading with '.', so it can only name a file in the runs directory.
bool valid_run_id(std::string_view id) {
  if (id.empty() || id.size() > 128 || id.front() == '.') return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
  });
}

// A run.get error as the HTTP status a download gets, with the daemon's own message.
Reply download_error(const jsonrpc::json& error) {
  const int code = error.value("code", jsonrpc::code::internal_error);
  const std::string message = error.value("message", std::string("run.get failed"));
  const unsigned status = code == jsonrpc::code::not_found          ? 404
                          : code == jsonrpc::code::unauthenticated  ? 401
                          : code == jsonrpc::code::forbidden        ? 403
                          : code == jsonrpc::code::invalid_params   ? 400
                          : code == jsonrpc::code::overloaded       ? 503
                                                                    : 500;
  return text(status, fmt::format("{}: {} (JSON-RPC {})", status, message, code));
}

std::string csv_number(const jsonrpc::json& value) {
  if (!value.is_number()) return "";  // null: no estimate (a stalled or failed point)
  const double x = value.get<double>();
  return std::isfinite(x) ? fmt::format("{:.9g}", x) : "";
}

std::string csv_text(const std::string& value) {
  if (value.find_first_of(",\"\n") == std::string::npos) return value;
  std::string quoted = "\"";
  for (char c : value) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

// The run's points, one line each: what the dashboard and a spreadsheet need of omega(f).
std::string csv_of(const jsonrpc::json& run) {
  std::string out = "index,frequency_hz,omega_rad_s,omega_err_rad_s,repeat,regime,status,message\n";
  for (const auto& p : run.value("points", jsonrpc::json::array())) {
    const auto status = p.value("status", jsonrpc::json(""));
    out += fmt::format("{},{},{},{},{},{},{},{}\n", p.value("index", 0), csv_number(p.value("frequency_hz", jsonrpc::json())),
                       csv_number(p.value("omega_rad_s", jsonrpc::json())), csv_number(p.value("omega_err_rad_s", jsonrpc::json())),
                       p.value("repeat", 0), csv_text(p.value("regime", std::string())),
                       csv_text(status.is_string() ? status.get<std::string>() : status.dump()),
                       csv_text(p.value("message", std::string())));
  }
  return out;
}

Reply attachment(std::string content_type, std::string body, const std::string& filename) {
  Reply reply;
  reply.content_type = std::move(content_type);
  reply.body = std::move(body);
  reply.headers = {{"Content-Disposition", "attachment; filename=\"" + filename + "\""},
                   {"Cache-Control", "no-cache"},
                   {"X-Content-Type-Options", "nosniff"}};
  return reply;
}

// GET /runs/ID.h5 | ID.csv: run.get through the dispatcher (so its role check applies as it is,
// observer and up), then the file it names, or its points as CSV.
Reply run_download(std::string_view name, const jsonrpc::Dispatcher& dispatcher, const jsonrpc::CallContext& ctx) {
  const auto dot = name.rfind('.');
  const auto kind = dot == std::string_view::npos ? std::string_view() : name.substr(dot);
  const auto id = name.substr(0, dot);
  if ((kind != ".h5" && kind != ".csv") || !valid_run_id(id)) {
    return text(404, "404 Not Found: '" + std::string(runs_prefix) + std::string(name) +
                         "': a run is downloaded as /runs/ID.h5 (its HDF5 file) or /runs/ID.csv (its points), with an id "
                         "from run.list");
  }
  const auto response = dispatcher.handle_json(jsonrpc::make_request("run.get", {{"id", std::string(id)}}, 1), ctx);
  if (!response) return text(500, "500 Internal Server Error: run.get gave no reply");
  if (response->contains("error")) return download_error(response->at("error"));
  const auto& run = response->at("result");
  if (run.value("state", std::string()) == "running") {
    return text(409, "409 Conflict: run '" + std::string(id) +
                         "' is still running; its file is complete once the sweep has ended (sweep.finished)");
  }
  if (kind == ".csv") return attachment("text/csv; charset=utf-8", csv_of(run), std::string(id) + ".csv");
  const std::string file = run.value("file", std::string());
  std::ifstream in(file, std::ios::binary);
  if (file.empty() || !in) {
    return text(404, "404 Not Found: run '" + std::string(id) + "' has no readable file ('" + file + "')");
  }
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return attachment("application/x-hdf5", std::move(bytes).str(), std::string(id) + ".h5");
}

}  // namespace

Reply route(const Request& request, const jsonrpc::Dispatcher& dispatcher, const jsonrpc::CallContext& ctx,
            const StaticFiles& files) {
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
  if (request.method != "GET") {
    // 405 only for what exists; a POST to an unknown path stays a 404 (a mistyped API URL).
    const bool exists = path == "/" || path == "/index.txt" || path.rfind(runs_prefix, 0) == 0 ||
                        files.lookup(path).lookup == StaticFiles::Lookup::found;
    if (!exists) return text(404, "404 Not Found: no resource at '" + path + "'; " + where_the_api_is());
    auto reply = text(405, "405 Method Not Allowed: '" + path + "' is a GET resource; " + where_the_api_is());
    reply.allow = "GET";
    return reply;
  }
  if (path.rfind(runs_prefix, 0) == 0) return run_download(path.substr(std::string_view(runs_prefix).size()), dispatcher, ctx);
  if (path == "/index.txt" || (path == "/" && (!files.available() || wants_text(request.accept)))) {
    return index_page(dispatcher, files);
  }
  return static_file(request, path, files);
}

Reply route(const Request& request, const jsonrpc::Dispatcher& dispatcher, const jsonrpc::CallContext& ctx) {
  static const StaticFiles none;
  return route(request, dispatcher, ctx, none);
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
  return path == rpc_path || path == websocket_path || path.rfind(runs_prefix, 0) == 0;
}

namespace {

// The comma-separated entries of a Sec-WebSocket-Protocol header, trimmed.
std::vector<std::string_view> protocol_list(std::string_view protocols) {
  std::vector<std::string_view> out;
  while (!protocols.empty()) {
    const auto comma = protocols.find(',');
    auto item = protocols.substr(0, comma);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\t')) item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\t')) item.remove_suffix(1);
    if (!item.empty()) out.push_back(item);
    if (comma == std::string_view::npos) break;
    protocols.remove_prefix(comma + 1);
  }
  return out;
}

}  // namespace

std::string websocket_protocol_token(std::string_view protocols) {
  const std::string_view prefix = websocket_token_prefix;
  for (const auto item : protocol_list(protocols)) {
    if (item.size() > prefix.size() && item.substr(0, prefix.size()) == prefix) return std::string(item.substr(prefix.size()));
  }
  return "";
}

bool offers_websocket_protocol(std::string_view protocols) {
  const auto list = protocol_list(protocols);
  return std::find(list.begin(), list.end(), std::string_view(websocket_protocol)) != list.end();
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
