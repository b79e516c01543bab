#pragma once
// A small synchronous WebSocket client for rheovaned's /ws: send JSON-RPC requests, read replies
// and pushed notifications, every wait bounded by a timeout. Used by `rheovane watch`-style
// commands and by the tests of the server's broadcast.
#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "rpc_client.hpp"

namespace rheovane::cli {

class WsClient {
 public:
  // url: "ws://127.0.0.1:7410/ws" or "http://127.0.0.1:7410" (the path defaults to /ws);
  // "wss://" or "https://" speak TLS, with RpcClient's certificate checks (tls_client.hpp).
  // Connects and completes the handshake within `timeout`; throws ConnectionError.
  WsClient(std::string url, std::chrono::milliseconds timeout);
  ~WsClient();
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  // Sends one text message; throws ConnectionError when it cannot be written within the timeout.
  void send(const json& message);
  void send_text(const std::string& text);

  // The next message (notification or reply), or nullopt when none arrives within `timeout`.
  // Throws ConnectionError when the daemon closed the connection.
  std::optional<json> read(std::chrono::milliseconds timeout);
  std::optional<std::string> read_text(std::chrono::milliseconds timeout);

  // Request/response over the socket; notifications that arrive meanwhile are kept for read().
  // Throws RpcCallError for an error reply, ConnectionError on timeout or close.
  json call(const std::string& method, json params = json::object());

  // Polite close (close frame, bounded by the timeout); idempotent.
  void close();
  [[nodiscard]] bool is_open() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rheovane::cli
