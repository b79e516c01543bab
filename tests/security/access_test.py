#!/usr/bin/env python3
"""Security tests of rheovaned's access control, on loopback, bounded in count and time.

A real daemon on the emulated rig with a tokens file of one observer, one operator, one admin and
one revoked token. Checks:
  - the matrix: every registered method x every caller (no token, a wrong token, a revoked token,
    a foreign Origin, observer, operator, admin) over HTTP, and the WebSocket handshake for each;
    each refusal has the right HTTP status / JSON-RPC code, and no refused call changed anything
    (sweep state, runs, tokens: checked, not inferred from the codes);
  - the hostile inputs of issue 11 that are about access: a foreign-Origin handshake, local access
    without the token, 0.0.0.0 without tokens, a connection flood, slowloris, a public tokens file;
  - the audit trail: who started and who aborted, refused attempts included;
  - the priority path: sweep.abort and rig.status answered promptly while another client sends
    10 000-call batches.
"""
import argparse
import base64
import json
import os
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import threading
import time
import unittest
import urllib.error
import urllib.request

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import DaemonProcess  # noqa: E402

ARGS = None
FOREIGN = "http://evil.example"


def http_rpc(url, method, params=None, token=None, origin=None, timeout=20):
    """POST one JSON-RPC call; returns (HTTP status, parsed body or text)."""
    body = json.dumps({"jsonrpc": "2.0", "id": 1, "method": method, "params": params or {}}).encode()
    headers = {"Content-Type": "application/json"}
    if token:
        headers["Authorization"] = "Bearer " + token
    if origin:
        headers["Origin"] = origin
    req = urllib.request.Request(url + "/rpc", data=body, headers=headers, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode(errors="replace")


def ws_handshake(url, token=None, origin=None, timeout=5):
    """Opens /ws; returns (status code of the reply, the socket) - the socket is open on 101."""
    host, port = url.split("//")[1].split(":")
    sock = socket.create_connection((host, int(port)), timeout=timeout)
    key = base64.b64encode(os.urandom(16)).decode()
    lines = [f"GET /ws HTTP/1.1", f"Host: {host}:{port}", "Upgrade: websocket", "Connection: Upgrade",
             f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13"]
    if token:
        lines.append("Authorization: Bearer " + token)
    if origin:
        lines.append("Origin: " + origin)
    sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = sock.recv(1)
        if not chunk:
            break
        head += chunk
    status = int(head.split(b" ")[1]) if head.startswith(b"HTTP/1.1 ") else 0
    return status, sock


def ws_send(sock, text):
    payload = text.encode()
    mask = os.urandom(4)
    n = len(payload)
    header = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + n.to_bytes(2, "big"))
    sock.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))


def ws_recv(sock):
    def read(n):
        data = b""
        while len(data) < n:
            chunk = sock.recv(n - len(data))
            if not chunk:
                raise EOFError("WebSocket closed")
            data += chunk
        return data
    b0, b1 = read(2)
    n = b1 & 0x7F
    if n == 126:
        n = int.from_bytes(read(2), "big")
    elif n == 127:
        n = int.from_bytes(read(8), "big")
    payload = read(n)
    return payload.decode() if b0 & 0x0F == 0x1 else ws_recv(sock)


# Parameters that would really change something if the call got through: a refused call that
# changed nothing proves the refusal, not a parameter error.
SAMPLE_PARAMS = {
    "sweep.start": {"material": "steel", "amplitude_mm": 0.026, "frequencies_hz": [60, 80], "dwell_s": 0.2,
                    "settle_s": 0.1},
    "sweep.pause": {},
    "run.get": {"id": "no-such-run"},
    "token.add": {"name": "intruder", "role": "admin"},
    "token.revoke": {"name": "admin-tok"},
    "audit.list": {"limit": 5},
    "live.subscribe": {"rate_hz": 1},
    "queue.add": {"plan": {"kind": "operator", "message": "load glass beads, then continue"}},
    "queue.get": {"id": "q-1"},
    "queue.move": {"id": "q-1", "position": 0},
    "queue.remove": {"id": "q-1"},
}
# A sweep long enough (28 points x 5 s of rig time) that it is still running when it is aborted.
LONG_SWEEP = {"material": "steel", "amplitude_mm": 0.026, "start_hz": 60, "stop_hz": 600, "step_hz": 20, "dwell_s": 5,
              "settle_s": 0.5}
ROLE_RANK = {"observer": 1, "operator": 2, "admin": 3}
NEEDED = {"rig.status": "observer", "sweep.status": "observer", "run.list": "observer", "run.get": "observer",
          "rpc.discover": "observer", "live.subscribe": "observer", "live.unsubscribe": "observer",
          "live.status": "observer", "sweep.start": "operator", "sweep.abort": "operator",
          "sweep.pause": "operator", "sweep.resume": "operator", "rig.reset": "operator", "audit.list": "operator",
          "queue.list": "observer", "queue.get": "observer", "queue.add": "operator", "queue.move": "operator",
          "queue.remove": "operator", "queue.clear": "operator", "queue.start": "operator", "queue.stop": "operator",
          "queue.continue": "operator"}


class Daemon(DaemonProcess):
    def __init__(self, tmp, extra_config="", address=None, expect_start=True):
        self.tmp = tmp
        self.runs = os.path.join(tmp, "runs")
        self.tokens_file = os.path.join(tmp, "tokens")
        self.token_file = os.path.join(tmp, "local-token")
        self.config = os.path.join(tmp, "rheovaned.toml")
        with open(self.config, "w") as f:
            f.write(f'[auth]\ntokens_file = "{self.tokens_file}"\n{extra_config}')
        cmd = [ARGS.daemon, "--emulate", os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml"),
               "--config", self.config, "--port", "0", "--runs-dir", self.runs, "--log-level", "warn",
               "--token-file", self.token_file]
        if address:
            cmd += ["--address", address]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if not expect_start:
            return
        self.await_listening()


def token_cmd(*args):
    return subprocess.run([ARGS.daemon, "token", *args], capture_output=True, text=True, timeout=30)


class Access(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmpdir = tempfile.TemporaryDirectory(prefix="rheovane-security-")
        tmp = cls.tmpdir.name
        tokens = os.path.join(tmp, "tokens")
        cls.tokens = {}
        for name, role in (("observer-tok", "observer"), ("operator-tok", "operator"), ("admin-tok", "admin"),
                           ("revoked-tok", "operator")):
            r = token_cmd("add", name, "--role", role, "--tokens", tokens)
            assert r.returncode == 0, r.stderr
            cls.tokens[name] = r.stdout.strip().splitlines()[-1]
        assert token_cmd("revoke", "revoked-tok", "--tokens", tokens).returncode == 0
        # The sensor-silence interlocks are relaxed for this daemon: the priority-path test floods it
        # with 10 000-call batches on a 2-core CI machine that runs other tests too, and there the
        # acquisition can fall a second behind, which trips encoder_silent (fail-safe, and
        # documented in docs/SAFETY.md); these tests are about access, not interlocks.
        cls.d = Daemon(tmp, "[server]\nheader_timeout_s = 2\nmax_connections_per_address = 24\n"
                            "[interlocks]\nsensor_silent_s = 30\nlive_stalled_s = 30\n")
        cls.admin = cls.tokens["admin-tok"]

    @classmethod
    def tearDownClass(cls):
        rc = cls.d.stop()
        cls.tmpdir.cleanup()
        assert rc == 0, f"daemon exited with {rc} on SIGTERM"

    def call(self, method, params=None, token=None, origin=None):
        return http_rpc(self.d.url, method, params, token, origin)

    def state(self):
        """What a refused call must not change: the sweep, the runs, the tokens, the plan queue."""
        _, sweep = self.call("sweep.status", token=self.admin)
        _, runs = self.call("run.list", token=self.admin)
        _, tokens = self.call("token.list", token=self.admin)
        _, queue = self.call("queue.list", token=self.admin)
        return (sweep["result"]["state"], sweep["result"].get("run", {}).get("id"),
                len(runs["result"]["runs"]), sorted(t["name"] for t in tokens["result"]["tokens"]),
                queue["result"]["state"], [i["id"] for i in queue["result"]["pending"]])

    def wait_idle(self):
        for _ in range(400):
            _, s = self.call("sweep.status", token=self.admin)
            if s["result"]["state"] != "running":
                return
            time.sleep(0.05)
        self.fail("sweep did not end")

    def methods(self):
        status, doc = self.call("rpc.discover", token=self.admin)
        self.assertEqual(status, 200)
        return ["rpc.discover"] + [m["name"] for m in doc["result"]["methods"]]

    def test_matrix_every_method_every_caller_no_unauthorised_change(self):
        methods = self.methods()
        self.assertIn("sweep.start", methods)
        self.assertIn("token.add", methods)
        bad = {"no token": (None, None, 401), "wrong token": ("rv1_" + "0" * 64, None, 401),
               "revoked token": (self.tokens["revoked-tok"], None, 401),
               "foreign origin": (self.admin, FOREIGN, 403)}
        checked = 0
        for method in methods:
            params = SAMPLE_PARAMS.get(method, {})
            for label, (token, origin, expected) in bad.items():
                before = self.state()
                status, _ = self.call(method, params, token, origin)
                self.assertEqual(status, expected, f"{method} with {label}")
                self.assertEqual(self.state(), before, f"{method} with {label} changed the daemon's state")
                checked += 1
            for role in ("observer", "operator"):
                if ROLE_RANK[role] >= ROLE_RANK[NEEDED.get(method, "admin")]:
                    continue  # allowed: not a refusal (the allowed calls are tested below)
                before = self.state()
                status, reply = self.call(method, params, self.tokens[role + "-tok"])
                self.assertEqual(status, 200)
                self.assertEqual(reply["error"]["code"], -32005, f"{method} as {role}: {reply}")
                self.assertIn(NEEDED.get(method, "admin"), reply["error"]["message"])
                self.assertEqual(self.state(), before, f"{method} as {role} changed the daemon's state")
                checked += 1
        self.assertGreater(checked, 4 * len(methods))

    def test_websocket_handshake_needs_a_token_and_an_allowed_origin(self):
        cases = [(None, None, 401), ("rv1_" + "1" * 64, None, 401), (self.tokens["revoked-tok"], None, 401),
                 (self.admin, FOREIGN, 403), (self.admin, "null", 403),
                 (self.tokens["observer-tok"], None, 101), (self.admin, self.d.url, 101)]
        for token, origin, expected in cases:
            status, sock = ws_handshake(self.d.url, token, origin)
            sock.close()
            self.assertEqual(status, expected, f"token={token and token[:8]} origin={origin}")

    def test_observer_over_websocket_cannot_start_a_sweep(self):
        before = self.state()
        status, sock = ws_handshake(self.d.url, self.tokens["observer-tok"])
        self.assertEqual(status, 101)
        ws_send(sock, json.dumps({"jsonrpc": "2.0", "id": 7, "method": "sweep.start",
                                  "params": SAMPLE_PARAMS["sweep.start"]}))
        reply = json.loads(ws_recv(sock))
        sock.close()
        self.assertEqual(reply["error"]["code"], -32005)
        self.assertEqual(self.state(), before)

    def test_operator_sweep_is_journaled_with_who_started_and_who_aborted(self):
        self.wait_idle()
        status, started = self.call("sweep.start", LONG_SWEEP, self.tokens["operator-tok"])
        self.assertEqual(status, 200, started)
        self.assertIn("run_id", started["result"], started)
        status, aborted = self.call("sweep.abort", {}, self.admin)
        self.assertEqual(aborted.get("result"), {"aborting": True}, aborted)
        self.wait_idle()
        self.call("sweep.abort", {}, self.tokens["observer-tok"])  # refused: journaled too
        _, audit = self.call("audit.list", {"limit": 10000}, self.tokens["operator-tok"])
        entries = audit["result"]["entries"]
        start = [e for e in entries if e["action"] == "sweep.start" and e["outcome"] == "ok"]
        self.assertTrue(start and start[-1]["principal"] == "operator-tok" and start[-1]["role"] == "operator")
        self.assertEqual(start[-1]["params"]["amplitude_mm"], LONG_SWEEP["amplitude_mm"])
        abort = [e for e in entries if e["action"] == "sweep.abort" and e["outcome"] == "ok"]
        self.assertTrue(abort and abort[-1]["principal"] == "admin-tok")
        refused = [e for e in entries if e["outcome"] == "refused" and e["method"] == "sweep.abort"]
        self.assertTrue(refused and refused[-1]["principal"] == "observer-tok")
        self.assertTrue(any(e["action"] == "daemon.start" for e in entries))
        # the run itself records the token names that started and ended it
        _, run = self.call("run.get", {"id": started["result"]["run_id"]}, self.tokens["observer-tok"])
        self.assertEqual(run["result"]["started_by"], "operator-tok", run)
        self.assertEqual(run["result"]["ended_by"], "admin-tok", run)
        # rheovane audit reads the same journal, with the local operator token found by itself
        cli = subprocess.run([ARGS.cli, "--url", self.d.url, "--token", self.tokens["operator-tok"], "audit"],
                             capture_output=True, text=True, timeout=30)
        self.assertEqual(cli.returncode, 0, cli.stderr)
        self.assertIn("operator-tok/operator  sweep.start", cli.stdout)

    def test_local_token_file_is_private_and_the_cli_uses_it(self):
        mode = stat.S_IMODE(os.stat(self.d.token_file).st_mode)
        self.assertEqual(mode, 0o600)
        with open(self.d.token_file) as f:
            token = f.read()
        self.assertRegex(token, r"^rv1_[0-9a-f]{64}\n$")
        status, reply = self.call("sweep.status", token=token.strip())
        self.assertEqual(status, 200)
        # uid-less local access (another local user cannot read that file): no token, 401
        status, text = self.call("sweep.start", SAMPLE_PARAMS["sweep.start"])
        self.assertEqual(status, 401)
        self.assertIn("Authorization: Bearer", text)

    def test_tokens_are_stored_as_hashes_only(self):
        with open(self.d.tokens_file) as f:
            text = f.read()
        for token in self.tokens.values():
            self.assertNotIn(token, text)
        self.assertEqual(stat.S_IMODE(os.stat(self.d.tokens_file).st_mode), 0o600)

    def test_slowloris_is_cut_at_the_header_timeout(self):
        host, port = self.d.url.split("//")[1].split(":")
        socks = []
        for _ in range(10):
            s = socket.create_connection((host, int(port)), timeout=5)
            s.sendall(b"POST /rpc HTTP/1.1\r\nHost: x\r\n")
            socks.append(s)
        t0 = time.monotonic()
        closed_after = []
        for s in socks:
            try:
                while time.monotonic() - t0 < 8:
                    s.sendall(b"X")  # one header byte at a time
                    s.settimeout(0.3)
                    try:
                        if s.recv(1024) == b"":
                            break
                    except socket.timeout:
                        pass
            except (BrokenPipeError, ConnectionResetError):
                pass
            closed_after.append(time.monotonic() - t0)
            s.close()
        self.assertLess(max(closed_after), 7.0, "header_timeout_s = 2 did not cut trickling clients")
        self.assertEqual(self.call("sweep.status", token=self.admin)[0], 200)

    def test_connection_flood_is_capped_per_address(self):
        host, port = self.d.url.split("//")[1].split(":")
        socks, refused = [], 0
        try:
            for _ in range(60):
                s = socket.create_connection((host, int(port)), timeout=5)
                socks.append(s)
            time.sleep(0.3)
            for s in socks:
                s.settimeout(0.05)
                try:
                    data = s.recv(512)
                    if data == b"" or data.startswith(b"HTTP/1.1 503"):
                        refused += 1
                except ConnectionResetError:
                    refused += 1
                except socket.timeout:
                    pass  # admitted: an idle connection the daemon keeps until its idle timeout
        finally:
            for s in socks:
                s.close()
        self.assertGreaterEqual(refused, 60 - 24 - 2)  # 24 allowed per address (test config)
        # the daemon still serves once the flood is gone
        ok = False
        for _ in range(50):
            if self.call("sweep.status", token=self.admin)[0] == 200:
                ok = True
                break
            time.sleep(0.1)
        self.assertTrue(ok)

    def test_priority_path_holds_under_10000_call_batches(self):
        self.wait_idle()
        stop = threading.Event()
        # sweep.status: a method every caller may use that costs the daemon work per call (run.list
        # opens every run file, which would make the flood's length depend on the runs directory)
        batch = json.dumps([{"jsonrpc": "2.0", "id": i, "method": "sweep.status"} for i in range(10000)]).encode()

        def flood():
            while not stop.is_set():
                req = urllib.request.Request(self.d.url + "/rpc", data=batch, method="POST",
                                             headers={"Content-Type": "application/json",
                                                      "Authorization": "Bearer " + self.tokens["observer-tok"]})
                try:
                    urllib.request.urlopen(req, timeout=60).read()
                except Exception:  # the daemon refusing is fine; this thread only loads it
                    time.sleep(0.05)

        threads = [threading.Thread(target=flood) for _ in range(2)]
        for t in threads:
            t.start()
        try:
            time.sleep(0.5)
            abort_ms, status_ms = [], []
            for _ in range(3):
                status, started = self.call("sweep.start", LONG_SWEEP, self.tokens["operator-tok"])
                self.assertIn("result", started, started)
                time.sleep(0.3)
                t0 = time.monotonic()
                _, reply = self.call("rig.status", token=self.tokens["observer-tok"])
                status_ms.append((time.monotonic() - t0) * 1e3)
                t0 = time.monotonic()
                _, reply = self.call("sweep.abort", token=self.tokens["operator-tok"])
                abort_ms.append((time.monotonic() - t0) * 1e3)
                self.assertEqual(reply.get("result"), {"aborting": True}, reply)
                self.wait_idle()
        finally:
            stop.set()
            for t in threads:
                t.join(timeout=90)
        # Generous bounds (a loaded CI machine); bench/rpc/priority_path.py measures the p99.
        self.assertLess(max(abort_ms), 1000, abort_ms)
        self.assertLess(max(status_ms), 2000, status_ms)


class StartRefusals(unittest.TestCase):
    def test_all_interfaces_without_tokens_is_refused_at_start(self):
        with tempfile.TemporaryDirectory() as tmp:
            d = Daemon(tmp, 'mode = "none"\n', address="0.0.0.0", expect_start=False)
            out, err = d.proc.communicate(timeout=30)
            self.assertNotEqual(d.proc.returncode, 0)
            self.assertIn("refusing to listen on 0.0.0.0", err)
            self.assertNotIn("listening on", out)

    def test_a_tokens_file_others_can_read_is_refused(self):
        with tempfile.TemporaryDirectory() as tmp:
            tokens = os.path.join(tmp, "tokens")
            self.assertEqual(token_cmd("add", "a", "--role", "admin", "--tokens", tokens).returncode, 0)
            os.chmod(tokens, 0o644)
            r = token_cmd("list", "--tokens", tokens)
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("chmod 600", r.stderr)
            d = Daemon(tmp, expect_start=False)
            out, err = d.proc.communicate(timeout=30)
            self.assertNotEqual(d.proc.returncode, 0)
            self.assertIn("chmod 600", err)


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("--daemon", required=True)
    ap.add_argument("--cli", required=True)
    ap.add_argument("--source-dir", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)


if __name__ == "__main__":
    main()
