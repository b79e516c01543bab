"""A Python handle on rheovaned, for people who script their experiments.

    from rheovane_client import Client
    rig = Client("http://127.0.0.1:7410")          # the local daemon's token is found by itself
    run = rig.sweep(amplitude_mm=0.026, freq="60:160:10", dwell_s=1)
    print(run["transitions"]["f1_hz"], run["file"])
    for note in rig.subscribe(["omega"], rate_hz=2):  # live notifications while a sweep runs
        print(note["method"], note["params"])

Every method is one JSON-RPC 2.0 call (the same as the CLI and the dashboard make: see
`rpc.discover`). Errors come as RheovaneError with the JSON-RPC code and message, the message
saying what was wrong and what to do. Python 3.11, the standard library, and Debian's
python3-websocket for subscribe().
"""
import json
import os
import time
import urllib.error
import urllib.parse
import urllib.request

__all__ = ["Client", "RheovaneError", "local_token"]


class RheovaneError(Exception):
    """A call that failed: `code` is the JSON-RPC error code (for example -32602 invalid params,
    -32000 busy, -32010 the rig is faulted), or None when no JSON-RPC answer came (then `status`
    may hold the HTTP status)."""

    def __init__(self, message, code=None, data=None, status=None):
        super().__init__(message if code is None else f"{message} (code {code})")
        self.message = message
        self.code = code
        self.data = data
        self.status = status


def local_token(url):
    """The operator token rheovaned wrote for its port on this machine, or None."""
    port = urllib.parse.urlsplit(url).port or 7410
    base = os.environ.get("XDG_RUNTIME_DIR") or os.environ.get("XDG_STATE_HOME") or os.path.join(
        os.path.expanduser("~"), ".local", "state")
    try:
        with open(os.path.join(base, "rheovane", f"token-{port}")) as f:
            return f.readline().strip() or None
    except OSError:
        return None


class Client:
    """One daemon at `url`. `token`: a bearer token; default RHEOVANE_TOKEN, else the local one."""

    def __init__(self, url="http://127.0.0.1:7410", token=None, timeout_s=30.0):
        self.url = url.rstrip("/")
        self.token = token or os.environ.get("RHEOVANE_TOKEN") or local_token(self.url)
        self.timeout_s = timeout_s
        self._next_id = 1

    # ------------------------------------------------------------------ the one primitive

    def call(self, method, **params):
        """Calls `method` with named parameters; returns its result or raises RheovaneError."""
        request_id = self._next_id
        self._next_id += 1
        body = json.dumps({"jsonrpc": "2.0", "id": request_id, "method": method, "params": params}).encode()
        headers = {"Content-Type": "application/json"}
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        req = urllib.request.Request(self.url + "/rpc", data=body, method="POST", headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as r:
                text = r.read().decode()
        except urllib.error.HTTPError as e:
            text = e.read().decode(errors="replace")
            raise RheovaneError(f"rheovaned at {self.url} answered HTTP {e.code} to {method}: {text.strip()[:300]}",
                                status=e.code) from None
        except (urllib.error.URLError, OSError) as e:
            raise RheovaneError(f"cannot reach rheovaned at {self.url}: {getattr(e, 'reason', e)}; is the daemon "
                                "running? (rheovaned --emulate scenes/surrogate-steel.toml)") from None
        try:
            reply = json.loads(text)
        except ValueError:
            raise RheovaneError(f"the server at {self.url} is not rheovaned: it answered {method} with "
                                f"{text.strip()[:120]!r}") from None
        if "error" in reply:
            e = reply["error"]
            raise RheovaneError(e.get("message", "(no message)"), e.get("code"), e.get("data"))
        return reply["result"]

    # ------------------------------------------------------------------ what people script

    def status(self):
        """The rig's state, its interlocks and readbacks (rig.status)."""
        return self.call("rig.status")

    def sweep(self, amplitude_mm, freq=None, *, wait=True, poll_s=0.25, **params):
        """Starts a sweep and, with wait (the default), returns the finished run (run.get).

        freq: "start:stop:step" in Hz (as the CLI; downwards when stop < start), or a list of Hz;
        other parameters as sweep.start takes them: dwell_s, settle_s, repeats, material, ...
        With wait=False returns sweep.start's result ({"run_id", "points", ...}) at once."""
        if isinstance(freq, str) and ":" in freq:
            start, stop, step = (float(x) for x in freq.split(":"))
            params.update(start_hz=start, stop_hz=stop, step_hz=step)
        elif freq is not None:
            params["frequencies_hz"] = [float(f) for f in (freq.split(",") if isinstance(freq, str) else freq)]
        started = self.call("sweep.start", amplitude_mm=amplitude_mm, **params)
        if not wait:
            return started
        run_id = started["run_id"]
        while True:
            run = self.call("sweep.status").get("run", {})
            if run.get("id") == run_id and run.get("state") != "running":
                return self.run(run_id)
            time.sleep(poll_s)

    def runs(self):
        """The stored runs, newest first (run.list)."""
        return self.call("run.list")["runs"]

    def run(self, run_id):
        """One run with its points and transitions (run.get)."""
        return self.call("run.get", id=run_id)

    def abort(self):
        """Aborts the running sweep: shaker and motor off (sweep.abort)."""
        return self.call("sweep.abort")

    def subscribe(self, streams=None, rate_hz=4.0, timeout_s=None):
        """Yields the daemon's notifications ({"method", "params"}) from /ws: the live streams
        asked for (omega, spectrum, point, sweep; default all) decimated to rate_hz, and the
        sweep's own (sweep.started, sweep.progress, sweep.finished, rig.state). Stops after
        timeout_s without a message (None: never) or when the caller stops iterating."""
        import websocket  # python3-websocket (Debian); only this method needs it

        parts = urllib.parse.urlsplit(self.url)
        ws_url = ("wss" if parts.scheme == "https" else "ws") + "://" + parts.netloc + "/ws"
        header = ["Authorization: Bearer " + self.token] if self.token else []
        try:
            ws = websocket.create_connection(ws_url, header=header, timeout=self.timeout_s, suppress_origin=True)
        except (OSError, websocket.WebSocketException) as e:
            raise RheovaneError(f"cannot open the live stream at {ws_url}: {e}") from None
        try:
            params = {"rate_hz": rate_hz}
            if streams:
                params["streams"] = list(streams)
            ws.send(json.dumps({"jsonrpc": "2.0", "id": 1, "method": "live.subscribe", "params": params}))
            ws.settimeout(timeout_s)
            while True:
                try:
                    message = json.loads(ws.recv())
                except websocket.WebSocketTimeoutException:
                    return
                if message.get("id") == 1:
                    if "error" in message:
                        e = message["error"]
                        raise RheovaneError(e.get("message", ""), e.get("code"), e.get("data"))
                    continue
                if "method" in message:
                    yield message
        finally:
            ws.close()
