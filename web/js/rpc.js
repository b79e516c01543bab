// The daemon's own API, as the CLI uses it: JSON-RPC 2.0 over POST /rpc, and the WebSocket /ws
// for the live streams. The token goes in "Authorization: Bearer" on POST; a browser cannot set
// headers on a WebSocket handshake, so there it is offered as the subprotocol "bearer.TOKEN"
// beside "rheovane.v1" (docs/SECURITY.md). It is kept in sessionStorage only.

const tokenKey = "rheovane.token";

export class RpcError extends Error {
  constructor(code, message, data) {
    super(message);
    this.code = code;
    this.data = data;
  }
}

// The token from ?token=... (then removed from the address bar and the history), else the
// session's; "" when there is none yet.
export function takeToken() {
  const url = new URL(window.location.href);
  const given = url.searchParams.get("token");
  if (given) {
    sessionStorage.setItem(tokenKey, given);
    url.searchParams.delete("token");
    history.replaceState(null, "", url.pathname + (url.search || "") + url.hash);
  }
  return sessionStorage.getItem(tokenKey) || "";
}

export function storeToken(token) {
  sessionStorage.setItem(tokenKey, token.trim());
}

export class Daemon {
  constructor(token) {
    this.token = token;
    this.nextId = 1;
    this.handlers = new Map();  // notification method -> [callback]
    this.onConnection = () => {};
    this.ws = null;
    this.retryMs = 500;
    this.closed = false;
  }

  headers(extra = {}) {
    return this.token ? { ...extra, Authorization: "Bearer " + this.token } : extra;
  }

  // One call; resolves to its result, rejects with RpcError (HTTP 401/403 included, code -32004).
  async call(method, params = {}) {
    const body = JSON.stringify({ jsonrpc: "2.0", id: this.nextId++, method, params });
    let reply;
    try {
      reply = await fetch("/rpc", { method: "POST", headers: this.headers({ "Content-Type": "application/json" }), body });
    } catch (e) {
      throw new RpcError(-32099, "the daemon cannot be reached (" + e.message + ")");
    }
    if (reply.status === 401 || reply.status === 403) {
      throw new RpcError(-32004, (await reply.text()).trim());
    }
    const text = await reply.text();
    let answer;
    try {
      answer = JSON.parse(text);
    } catch {
      throw new RpcError(-32603, `HTTP ${reply.status}: ${text.trim()}`);
    }
    if (answer.error) throw new RpcError(answer.error.code, answer.error.message, answer.error.data);
    return answer.result;
  }

  on(method, callback) {
    if (!this.handlers.has(method)) this.handlers.set(method, []);
    this.handlers.get(method).push(callback);
  }

  // Opens /ws and subscribes to `streams` (all when empty) at `rateHz`; reconnects with a
  // backoff. onConnection(true, subscription) once the daemon confirmed the subscription: its
  // reply names the streams and the token's role (the page hides an operator's controls from
  // an observer; the daemon checks every call regardless).
  connect(rateHz, streams = []) {
    const scheme = window.location.protocol === "https:" ? "wss:" : "ws:";
    const protocols = ["rheovane.v1"];
    if (this.token) protocols.push("bearer." + this.token);
    const ws = new WebSocket(`${scheme}//${window.location.host}/ws`, protocols);
    this.ws = ws;
    const subscribeId = this.nextId++;
    ws.onopen = () => {
      this.retryMs = 500;
      const params = { rate_hz: rateHz };
      if (streams.length) params.streams = streams;
      ws.send(JSON.stringify({ jsonrpc: "2.0", id: subscribeId, method: "live.subscribe", params }));
    };
    ws.onmessage = (event) => {
      const message = JSON.parse(event.data);
      if (!message.method) {  // the reply to live.subscribe
        if (message.id === subscribeId) this.onConnection(!message.error, message.result || {}, message.error);
        return;
      }
      for (const callback of this.handlers.get(message.method) || []) callback(message.params);
    };
    ws.onclose = () => {
      this.onConnection(false);
      if (this.closed) return;
      setTimeout(() => this.connect(rateHz, streams), this.retryMs);
      this.retryMs = Math.min(8000, this.retryMs * 2);
    };
  }

  close() {
    this.closed = true;
    if (this.ws) this.ws.close();
  }

  // A run's file or CSV, fetched with the token and handed to the browser as a download.
  async download(path, filename) {
    const reply = await fetch(path, { headers: this.headers() });
    if (!reply.ok) throw new RpcError(-32001, `HTTP ${reply.status}: ${(await reply.text()).trim()}`);
    const url = URL.createObjectURL(await reply.blob());
    const a = document.createElement("a");
    a.href = url;
    a.download = filename;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  }
}
