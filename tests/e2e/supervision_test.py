#!/usr/bin/env python3
"""End-to-end test of the supervisor: rheovaned on the surrogate rig with injected faults, driven
by the rheovane CLI and raw JSON-RPC. An interlock trips mid-run (shaker and motor off, the run
faulted with the interlock's name and values), the fault stays latched until `rheovane reset`,
and `rheovane pause --now` / `rheovane resume` redo the interrupted point. Talks to 127.0.0.1 only.
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.request

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import DaemonProcess, auth_headers, local_token  # noqa: E402

ARGS = None


class Daemon(DaemonProcess):
    def __init__(self, scene, runs_dir):
        self.proc = subprocess.Popen(
            [ARGS.daemon, "--emulate", scene, "--port", "0", "--runs-dir", runs_dir, "--log-level", "warn"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.await_listening()


def rpc(url, method, params=None):
    body = json.dumps({"jsonrpc": "2.0", "id": 1, "method": method, "params": params or {}}).encode()
    req = urllib.request.Request(url + "/rpc", data=body, method="POST", headers=auth_headers(url))
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read().decode())


def wait_for(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


class Supervision(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="rheovane-supervision-")
        self.daemon = None

    def tearDown(self):
        if self.daemon:
            self.assertEqual(self.daemon.stop(), 0, "daemon must exit 0 on SIGTERM")
        self.tmp.cleanup()

    def start(self, scene):
        self.daemon = Daemon(scene, os.path.join(self.tmp.name, "runs"))
        return self.daemon.url

    def cli(self, *args):
        return subprocess.run([ARGS.cli, "--url", self.daemon.url, *args], capture_output=True, text=True,
                              timeout=120)

    def rig(self):
        return rpc(self.daemon.url, "rig.status")["result"]

    def test_interlock_trip_latches_until_reset(self):
        self.start(os.path.join(ARGS.source_dir, "scenes", "surrogate-fault-current.toml"))
        r = self.cli("--json", "sweep", "--amplitude-mm", "0.026", "--freq", "100,120,140,160", "--dwell", "2",
                     "--settle", "0.5")
        self.assertNotEqual(r.returncode, 0, "a faulted sweep must not exit 0")
        run = json.loads(r.stdout)
        self.assertEqual(run["state"], "faulted", run)
        self.assertEqual(run["fault"]["interlock"], "motor_current", run)
        self.assertGreater(run["fault"]["value"], 1.0)
        self.assertIn("rig.reset", run["message"])
        self.assertTrue(any(p["status"] == "faulted" for p in run["points"]), run["points"])
        rig = self.rig()
        self.assertEqual(rig["state"], "faulted")
        self.assertFalse(rig["shaker"]["output_on"])
        self.assertFalse(rig["motor"]["output_on"])
        status = self.cli("status")
        self.assertIn("faulted", status.stdout)
        self.assertIn("rheovane reset", status.stdout)
        refused = rpc(self.daemon.url, "sweep.start", {"amplitude_mm": 0.026, "frequencies_hz": [100]})
        self.assertEqual(refused["error"]["code"], -32010, refused)
        self.assertIn("motor_current", refused["error"]["message"])
        self.assertIn("rig.reset", refused["error"]["message"])
        self.assertEqual(self.cli("reset").returncode, 0)
        self.assertEqual(self.rig()["state"], "idle")
        # The supply still climbs (nothing was repaired): the next run trips again at once.
        started = rpc(self.daemon.url, "sweep.start", {"amplitude_mm": 0.026, "frequencies_hz": [100], "dwell_s": 2})
        self.assertIn("result", started, started)
        wait_for(lambda: self.rig()["state"] == "faulted", 10, "the second trip")

    def test_pause_now_and_resume_redo_the_point(self):
        scene = os.path.join(self.tmp.name, "paced.toml")
        with open(scene, "w") as f:
            f.write("[scene]\nname = 'paced'\nmodel = 'surrogate'\npace = 1.0\n[material]\nname = 'steel'\n")
        self.start(scene)
        r = self.cli("sweep", "--no-wait", "--amplitude-mm", "0.026", "--freq", "100,140", "--dwell", "0.8",
                     "--settle", "0.4")
        self.assertEqual(r.returncode, 0, r.stderr)
        run_id = r.stdout.strip()
        wait_for(lambda: self.rig()["state"] == "running" and self.rig()["shaker"].get("output_on"), 10,
                 "the first point to drive the shaker")
        p = self.cli("pause", "--now")
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("paused", p.stdout)
        wait_for(lambda: not self.rig()["shaker"]["output_on"], 1.0, "the shaker off after pause --now")
        time.sleep(0.5)
        self.assertEqual(self.rig()["state"], "paused")
        self.assertIn("paused", self.cli("status").stdout)
        again = self.cli("resume")
        self.assertEqual(again.returncode, 0, again.stderr)
        wait_for(lambda: rpc(self.daemon.url, "sweep.status")["result"].get("rig_state") == "idle", 30,
                 "the sweep to finish")
        run = rpc(self.daemon.url, "run.get", {"id": run_id})["result"]
        self.assertEqual(run["state"], "complete", run)
        statuses = [(p["frequency_hz"], p["status"]) for p in run["points"]]
        self.assertEqual(statuses, [(100.0, "discarded"), (100.0, "ok"), (140.0, "ok")], statuses)


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--daemon", required=True)
    p.add_argument("--cli", required=True)
    p.add_argument("--source-dir", required=True)
    ARGS, rest = p.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])
