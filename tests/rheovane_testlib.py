"""Shared helpers of the Python tests and benches that run rheovaned and talk to it over HTTP
without the CLI: the local operator token it wrote for its port (where the rheovane CLI finds it
too), one JSON-RPC call, a wait on an observed condition, and the start/stop of a daemon process."""
import json
import os
import signal
import subprocess
import time
import urllib.request


def local_token(url):
    port = url.rsplit(":", 1)[1].split("/")[0]
    if os.environ.get("XDG_RUNTIME_DIR"):
        base = os.environ["XDG_RUNTIME_DIR"]
    else:
        base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.environ.get("HOME", "/tmp"), ".local", "state")
    with open(os.path.join(base, "rheovane", "token-" + port)) as f:
        return f.readline().strip()


def auth_headers(url):
    return {"Content-Type": "application/json", "Authorization": "Bearer " + local_token(url)}


def rpc(url, method, params=None, timeout=10):
    """One JSON-RPC call with the local token; the whole reply (result or error)."""
    body = json.dumps({"jsonrpc": "2.0", "id": 1, "method": method, "params": params or {}}).encode()
    req = urllib.request.Request(url + "/rpc", data=body, method="POST", headers=auth_headers(url))
    with urllib.request.urlopen(req, timeout=timeout) as r:
        return json.loads(r.read().decode())


def wait_for(what, predicate, timeout_s=30.0):
    """Polls predicate() until it returns a true value (returned), or fails naming what it waited for."""
    until = time.monotonic() + timeout_s
    while time.monotonic() < until:
        v = predicate()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"waited {timeout_s} s for {what}")


class DaemonProcess:
    """A rheovaned child process: the URL from its "listening on" line, and a SIGTERM stop."""

    stop_timeout_s = 15

    def await_listening(self):
        line = self.proc.stdout.readline()
        if "listening on" not in line:
            self.proc.kill()
            raise RuntimeError("daemon did not start: " + line + self.proc.stderr.read())
        self.url = line.split()[3]  # "rheovaned listening on http://127.0.0.1:PORT (...)"

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=self.stop_timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise


class EmulatedDaemon(DaemonProcess):
    """rheovaned on an emulated rig (a scene file), on a free loopback port, writing to runs_dir."""

    def __init__(self, daemon, scene, runs_dir, stop_timeout_s=15):
        self.stop_timeout_s = stop_timeout_s
        self.proc = subprocess.Popen(
            [daemon, "--emulate", scene, "--port", "0", "--runs-dir", runs_dir, "--log-level", "warn"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.await_listening()
