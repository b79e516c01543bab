#pragma once
// The CLI's JSON-RPC client: one call = POST /rpc over a kept-alive HTTP connection, connect,
// request and response all under one deadline. JSON-RPC errors and transport failures become
// two distinct exception types so the CLI can print what to do about each.
#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include <boost/asio/ip/tcp.hpp>
#include <nlohmann/json.hpp>

namespace rheovane::cli {

using json = nlohmann::json;

// The daemon answered with a JSON-RPC error object.
class RpcCallError : public std::runtime_error {
 public:
  RpcCallError(int code, std::string message, json data = nullptr)
      : std::runtime_error(std::move(message)), code_(code), data_(std::move(data)) {}
  [[nodiscard]] int code() const { return code_; }
  [[nodiscard]] const json& data() const { return data_; }

 private:
  int code_;
  json data_;
};

// The daemon could not be reached, or did not answer in time, or answered something that is not
// a JSON-RPC response (wrong HTTP status, not JSON). The message says what to do.
class ConnectionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The daemon answered, but not with a JSON-RPC response (an HTTP error status, a body that is not
// JSON, a reply to another id). A ConnectionError, so one catch covers "talking to it failed".
class ProtocolError : public ConnectionError {
 public:
  using ConnectionError::ConnectionError;
};

// "http://127.0.0.1:7410", "https://lab-pc:7410", "127.0.0.1:7410", "ws://127.0.0.1:7410/ws",
// "localhost" -> parts.
struct DaemonUrl {
  std::string scheme = "http";
  std::string host = "127.0.0.1";
  std::uint16_t port = 7410;
  std::string path;  // as given, may be empty
  [[nodiscard]] std::string origin() const { return scheme + "://" + host + ":" + std::to_string(port); }
};
// Throws std::invalid_argument naming the URL and the expected form.
DaemonUrl parse_daemon_url(const std::string& url);

// The bearer token to present to the daemon at `url`: $RHEOVANE_TOKEN (set by --token) when
// given, else, for a daemon on this machine (127.x, localhost, ::1), the local operator token
// it wrote at start (token_paths::local_token_file(port)); "" when there is none.
std::string find_token(const DaemonUrl& url);

class RpcClient {
 public:
  // Presents find_token(url) unless set_token() says otherwise. An https:// URL speaks TLS and
  // checks the daemon's certificate and host name (tls_client.hpp: --cafile / RHEOVANE_CAFILE).
  RpcClient(std::string url, std::chrono::milliseconds timeout);
  ~RpcClient();
  RpcClient(const RpcClient&) = delete;
  RpcClient& operator=(const RpcClient&) = delete;

  // Sends a request and returns its "result"; throws RpcCallError or ConnectionError.
  json call(const std::string& method, json params = json::object());
  // Sends a notification (no reply expected; the daemon answers 204).
  void notify(const std::string& method, json params = json::object());

  [[nodiscard]] const std::string& url() const { return url_; }
  void set_timeout(std::chrono::milliseconds timeout) { timeout_ = timeout; }
  // The bearer token sent with each request ("" sends none).
  void set_token(std::string token) { token_ = std::move(token); }

 private:
  struct Connection;
  struct Reply {
    unsigned status = 0;
    std::string body;
  };
  Reply post_json(const std::string& body, const std::string& method);
  using tcp_endpoints = boost::asio::ip::tcp::resolver::results_type;
  void connect(const tcp_endpoints& endpoints, std::chrono::steady_clock::time_point deadline);

  std::string url_;
  DaemonUrl endpoint_;
  std::chrono::milliseconds timeout_;
  std::string token_;
  std::int64_t next_id_ = 1;
  std::unique_ptr<Connection> connection_;
};

}  // namespace rheovane::cli
