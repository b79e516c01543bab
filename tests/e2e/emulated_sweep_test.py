#!/usr/bin/env python3
"""End-to-end test: rheovaned on the emulated rig, sweeps run with the rheovane CLI.

Checks what a technician relies on: f1 within 5% of sqrt(g/A)/2pi for the seed's three
amplitudes, every point stored in the run's HDF5 file with its metadata, and bad requests
answered with the right JSON-RPC error while the daemon keeps serving. Talks to 127.0.0.1 only.
"""
import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.error
import urllib.request

import h5py

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import EmulatedDaemon, auth_headers, local_token  # noqa: E402

ARGS = None


def theory_f1(a_mm):
    return math.sqrt(9.81 / (a_mm * 1e-3)) / (2 * math.pi)




class WebSocket:
    """Just enough of RFC 6455 for a test client: handshake, masked text frames out, text in."""

    def __init__(self, url, timeout=10):
        import base64
        import socket
        host, port = url.split("//")[1].split(":")
        self.sock = socket.create_connection((host, int(port)), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET /ws HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
                           f"Authorization: Bearer {local_token(url)}\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                           "Sec-WebSocket-Version: 13\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            head += self.sock.recv(1)
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise RuntimeError("WebSocket upgrade refused: " + head.decode(errors="replace"))

    def _read(self, n):
        data = b""
        while len(data) < n:
            chunk = self.sock.recv(n - len(data))
            if not chunk:
                raise EOFError("WebSocket closed")
            data += chunk
        return data

    def send(self, text):
        payload = text.encode()
        mask = os.urandom(4)
        n = len(payload)
        header = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + n.to_bytes(2, "big"))
        self.sock.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def recv(self):
        b0, b1 = self._read(2)
        n = b1 & 0x7F
        if n == 126:
            n = int.from_bytes(self._read(2), "big")
        elif n == 127:
            n = int.from_bytes(self._read(8), "big")
        payload = self._read(n)
        if b0 & 0x0F == 0x8:
            raise EOFError("WebSocket closed by server")
        return payload.decode() if b0 & 0x0F == 0x1 else self.recv()

    def close(self):
        self.sock.close()


def post(url, body, content_type="application/json"):
    req = urllib.request.Request(url + "/rpc", data=body.encode(), method="POST",
                                 headers={"Content-Type": content_type, "Authorization": "Bearer " + local_token(url)})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()


def rpc(url, method, params=None, id_=1):
    status, text = post(url, json.dumps({"jsonrpc": "2.0", "id": id_, "method": method, "params": params or {}}))
    return json.loads(text)


class EmulatedSweep(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="rheovane-e2e-")
        cls.runs = os.path.join(cls.tmp.name, "runs")
        scene = os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")
        cls.daemon = EmulatedDaemon(ARGS.daemon, scene, cls.runs, stop_timeout_s=10)

    @classmethod
    def tearDownClass(cls):
        rc = cls.daemon.stop()
        cls.tmp.cleanup()
        assert rc == 0, f"daemon exited with {rc} on SIGTERM"

    def cli(self, *args):
        return subprocess.run([ARGS.cli, "--url", self.daemon.url, *args], capture_output=True, text=True, timeout=300)

    def sweep(self, a_mm, freq, dwell="1", extra=()):
        r = self.cli("--json", "sweep", "--material", "steel", "--amplitude-mm", str(a_mm), "--freq", freq,
                     "--dwell", dwell, "--settle", "0.5", *extra)
        self.assertEqual(r.returncode, 0, r.stderr)
        return json.loads(r.stdout)

    def test_f1_within_5_percent_of_theory_for_the_seeds_amplitudes(self):
        for a_mm in (0.014, 0.026, 0.053):
            f1 = theory_f1(a_mm)
            step = round(0.02 * f1, 2)
            run = self.sweep(a_mm, f"{0.6 * f1:.2f}:{1.6 * f1:.2f}:{step}")
            measured = run["transitions"]["f1_hz"]
            self.assertIsNotNone(measured, run["transitions"])
            self.assertLess(abs(measured - f1) / f1, 0.05, f"A={a_mm} mm: f1 {measured} vs theory {f1}")
            self.assertAlmostEqual(run["transitions"]["f1_theory_hz"], f1, delta=1e-6 * f1)

    def test_wide_sweep_has_plateau_and_recovery(self):
        run = self.sweep(0.026, "30:700:20", dwell="2")
        t = run["transitions"]
        f1 = theory_f1(0.026)
        self.assertAlmostEqual(t["omega_max_rad_s"], 4.66 * 0.026, delta=0.15 * 4.66 * 0.026)
        self.assertIsNotNone(t["f2_hz"])
        self.assertLess(abs(t["f2_hz"] / f1 - 3.5) / 3.5, 0.1, t)
        regimes = [p["regime"] for p in run["points"]]
        self.assertEqual(regimes[0], "frictional")
        self.assertIn("fluidized", regimes)
        self.assertEqual(regimes[-1], "recovered")
        self.check_file(run)

    def check_file(self, run):
        path = run["file"]
        self.assertTrue(path.endswith(".h5") and os.path.exists(path), path)
        self.assertFalse(os.path.exists(path + ".part"))
        with h5py.File(path, "r") as f:
            self.assertEqual(f.attrs["default"], "entry")
            e = f["entry"]
            self.assertEqual(e.attrs["NX_class"], "NXentry")
            self.assertEqual(e.attrs["material"], "steel")
            self.assertAlmostEqual(e.attrs["amplitude_mm"], 0.026)
            self.assertTrue(e.attrs["scene"].endswith("surrogate-steel.toml"))
            self.assertTrue(e.attrs["software_version"])
            self.assertTrue(e.attrs["requested_by"].startswith("127.0.0.1:"))
            self.assertEqual(e.attrs["requested_via"], "http")
            for key in ("start_time", "end_time", "plan", "status"):
                self.assertIn(key, e)
            self.assertEqual(e["status"][()].decode(), "complete")
            data = e["data"]
            self.assertEqual(data.attrs["signal"], "omega")
            self.assertEqual(data.attrs["axes"], "frequency")
            self.assertEqual(data["omega"].attrs["units"], "rad/s")
            n = len(run["points"])
            self.assertEqual(data["frequency"].shape, (n,))
            self.assertEqual(len(e["points"]), n)
            for name, g in e["points"].items():
                self.assertEqual(g["theta"].attrs["NX_class"], "NXlog")
                self.assertEqual(g["theta/value"].attrs["units"], "rad")
                self.assertEqual(g["dz/value"].attrs["units"], "m")
                self.assertGreater(g["theta/value"].shape[0], 300)
                self.assertGreater(g["dz/value"].shape[0], 2500)
                self.assertEqual(g["spectrum/power"].attrs["units"], "mm^2/Hz")
                self.assertEqual(g.attrs["status"], "ok")
                # The drive reference: the f line's amplitude in Delta Z is the plate's A.
                self.assertAlmostEqual(g.attrs["drive_amplitude_m"], 0.026e-3, delta=0.004e-3)
                self.assertTrue(math.isfinite(g.attrs["drive_phase_rad"]))
                self.assertGreater(g.attrs["dwell_taken_s"], 1.9)
        listed = rpc(self.daemon.url, "run.list")["result"]["runs"]
        self.assertIn(run["id"], [r["id"] for r in listed])

    def expect_error(self, reply, code, mentions=None):
        self.assertIn("error", reply, reply)
        self.assertEqual(reply["error"]["code"], code, reply)
        if mentions:
            self.assertIn(mentions, reply["error"]["message"])

    def test_bad_requests_get_the_right_errors_and_the_daemon_keeps_serving(self):
        url = self.daemon.url
        status, text = post(url, '{"jsonrpc": "2.0", "method": ')
        self.expect_error(json.loads(text), -32700)
        self.expect_error(json.loads(post(url, '{"method": "rig.status", "id": 1}')[1]), -32600)
        self.expect_error(rpc(url, "no.such.method"), -32601, "no.such.method")
        base = {"amplitude_mm": 0.026, "start_hz": 30, "stop_hz": 100, "step_hz": 10}
        self.expect_error(rpc(url, "sweep.start", {**base, "amplitude_mm": 3.0}), -32602, "amplitude_mm")
        self.expect_error(rpc(url, "sweep.start", {**base, "start_hz": 0}), -32602, "start_hz")
        self.expect_error(rpc(url, "sweep.start", {"amplitude_mm": 0.026, "frequencies_hz": [50, -5]}), -32602, "> 0")
        self.expect_error(rpc(url, "sweep.start", {**base, "dwell_s": 0}), -32602, "dwell")
        self.expect_error(rpc(url, "run.get", {"id": "run-unknown"}), -32001)
        # A notification gets no reply; a batch gets one reply per request.
        status, text = post(url, '{"jsonrpc": "2.0", "method": "rig.status"}')
        self.assertIn(status, (200, 204))
        self.assertEqual(text.strip(), "")
        status, text = post(url, json.dumps([{"jsonrpc": "2.0", "id": 7, "method": "rig.status"},
                                             {"jsonrpc": "2.0", "id": 8, "method": "nope"}]))
        replies = {r["id"]: r for r in json.loads(text)}
        self.assertIn("result", replies[7])
        self.expect_error(replies[8], -32601)
        # Still serving, and nothing was switched on by the rejected requests.
        status_reply = rpc(url, "rig.status")["result"]
        self.assertFalse(status_reply["shaker"]["output_on"])
        self.assertFalse(status_reply["motor"]["output_on"])

    def test_cli_reports_rejections_with_exit_codes(self):
        r = self.cli("sweep", "--amplitude-mm", "5", "--freq", "30:100:10")
        self.assertEqual(r.returncode, 2)
        self.assertIn("amplitude_mm", r.stderr)
        r = self.cli("sweep", "--amplitude-mm", "0.026", "--freq", "thirty")
        self.assertEqual(r.returncode, 2)
        r = self.cli("show", "run-unknown")
        self.assertEqual(r.returncode, 4)
        r = subprocess.run([ARGS.cli, "--url", "http://127.0.0.1:1", "status"], capture_output=True, text=True, timeout=30)
        self.assertEqual(r.returncode, 3)
        self.assertIn("cannot reach", r.stderr)

    def test_progress_arrives_as_websocket_notifications(self):
        ws = WebSocket(self.daemon.url)
        try:
            ws.send(json.dumps({"jsonrpc": "2.0", "id": 1, "method": "sweep.start",
                                "params": {"amplitude_mm": 0.026, "frequencies_hz": [60, 120, 180], "dwell_s": 1}}))
            methods, progress, run_id = [], [], None
            deadline = time.time() + 60
            while time.time() < deadline:
                msg = json.loads(ws.recv())
                if msg.get("id") == 1:
                    self.assertIn("result", msg, msg)
                    run_id = msg["result"]["run_id"]
                    continue
                methods.append(msg["method"])
                self.assertNotIn("id", msg, "a notification carries no id")
                if msg["method"] == "sweep.progress":
                    progress.append(msg["params"]["point"]["frequency_hz"])
                if msg["method"] == "sweep.finished":
                    self.assertEqual(msg["params"]["state"], "complete")
                    self.assertEqual(msg["params"]["id"], run_id)
                    break
            # The rig's state changes (rig.state) come interleaved with the sweep's own notifications.
            self.assertIn("rig.state", methods)
            sweep_methods = [m for m in methods if m.startswith("sweep.")]
            self.assertEqual(sweep_methods[0], "sweep.started")
            self.assertEqual(sweep_methods[-1], "sweep.finished")
            self.assertEqual(progress, [60, 120, 180])
        finally:
            ws.close()

    def test_discover_documents_the_api(self):
        doc = rpc(self.daemon.url, "rpc.discover")["result"]
        self.assertIn("openrpc", doc)
        names = {m["name"] for m in doc["methods"]}
        self.assertTrue({"rig.status", "sweep.start", "sweep.status", "sweep.abort", "run.list", "run.get"} <= names)


class WireEmulatedSweep(unittest.TestCase):
    """The same daemon with the scene's transport = "wire": real drivers against virtual instruments
    over loopback TCP, a pty and the CAN stand-in, in real time."""

    def test_sweep_through_the_real_drivers(self):
        with tempfile.TemporaryDirectory(prefix="rheovane-e2e-wire-") as tmp:
            scene = os.path.join(ARGS.source_dir, "scenes", "wire-glass.toml")
            daemon = EmulatedDaemon(ARGS.daemon, scene, os.path.join(tmp, "runs"))
            try:
                status = rpc(daemon.url, "rig.status")["result"]
                self.assertTrue(status["shaker"]["endpoint"].startswith("tcp://127.0.0.1:"), status)
                self.assertTrue(status["laser"]["endpoint"].startswith("serial://"), status)
                r = subprocess.run([ARGS.cli, "--url", daemon.url, "--json", "sweep", "--material", "glass",
                                    "--amplitude-mm", "0.026", "--freq", "60,200", "--dwell", "1", "--settle", "0.5"],
                                   capture_output=True, text=True, timeout=120)
                self.assertEqual(r.returncode, 0, r.stderr)
                run = json.loads(r.stdout)
                self.assertEqual(run["state"], "complete")
                low, high = run["points"]
                self.assertEqual(low["regime"], "frictional")
                self.assertGreater(high["omega_rad_s"], 0.05)
                with h5py.File(run["file"], "r") as f:
                    for name, g in f["entry/points"].items():
                        # 1 s at 1.5 kHz: 1500 (measured 1500-1501 per point at load 12, right after
                        # the daemon started); 5 % leaves room for a lost value or a stamp at an edge.
                        n_dz = g["dz/value"].shape[0]
                        self.assertTrue(1425 <= n_dz <= 1575, f"{name}: {n_dz} laser samples in a 1 s dwell at 1.5 kHz")
                        self.assertGreater(g["theta/value"].shape[0], 100)
                off = rpc(daemon.url, "rig.status")["result"]
                self.assertFalse(off["shaker"]["output_on"])
                self.assertFalse(off["motor"]["output_on"])
            finally:
                self.assertEqual(daemon.stop(), 0)


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--daemon", required=True)
    p.add_argument("--cli", required=True)
    p.add_argument("--source-dir", required=True)
    ARGS, rest = p.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])
