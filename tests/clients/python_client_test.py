#!/usr/bin/env python3
"""The Python client (clients/python/rheovane_client.py) against rheovaned on the emulated steel
rig: a sweep returns the finished run, runs() and run() find it, errors are RheovaneError with
the JSON-RPC code, subscribe() yields live notifications during a sweep, and the worked example
writes its figure. Talks to 127.0.0.1 only."""
import argparse
import os
import subprocess
import sys
import tempfile
import threading
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
from rheovane_testlib import EmulatedDaemon  # noqa: E402

ARGS = None




class PythonClient(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        sys.path.insert(0, os.path.join(ARGS.source_dir, "clients", "python"))
        global rc
        import rheovane_client as rc  # noqa: F401
        cls.tmp = tempfile.TemporaryDirectory(prefix="rheovane-pyclient-")
        scene = os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")
        cls.daemon = EmulatedDaemon(ARGS.daemon, scene, os.path.join(cls.tmp.name, "runs"))
        cls.client = rc.Client(cls.daemon.url)

    @classmethod
    def tearDownClass(cls):
        code = cls.daemon.stop()
        cls.tmp.cleanup()
        assert code == 0, f"daemon exited with {code} on SIGTERM"

    def test_a_sweep_returns_the_finished_run_that_runs_and_run_find(self):
        run = self.client.sweep(amplitude_mm=0.026, freq="80:140:20", dwell_s=0.5, settle_s=0.2)
        self.assertEqual(run["state"], "complete")
        self.assertEqual([p["frequency_hz"] for p in run["points"]], [80, 100, 120, 140])
        self.assertTrue(os.path.exists(run["file"]), run["file"])
        self.assertIn(run["id"], [r["id"] for r in self.client.runs()])
        self.assertEqual(self.client.run(run["id"])["points"][2]["frequency_hz"], 120)

    def test_errors_carry_the_json_rpc_code_and_message(self):
        with self.assertRaises(rc.RheovaneError) as bad:
            self.client.sweep(amplitude_mm=5.0, freq="30:100:10")
        self.assertEqual(bad.exception.code, -32602)
        self.assertIn("amplitude_mm", bad.exception.message)
        with self.assertRaises(rc.RheovaneError) as missing:
            self.client.run("run-nope")
        self.assertEqual(missing.exception.code, -32001)
        with self.assertRaises(rc.RheovaneError) as no_token:
            rc.Client(self.daemon.url, token="wrong").status()
        self.assertEqual(no_token.exception.status, 401)

    def test_subscribe_yields_live_notifications_during_a_sweep(self):
        started = threading.Event()

        def sweep():
            started.wait(10)
            self.client.sweep(amplitude_mm=0.026, freq="100,120,140", dwell_s=1.0, settle_s=0.2)

        t = threading.Thread(target=sweep)
        t.start()
        methods = set()
        try:
            for note in self.client.subscribe(rate_hz=10, timeout_s=20):
                started.set()
                methods.add(note["method"])
                if note["method"] == "sweep.finished":
                    break
        finally:
            started.set()
            t.join(60)
        self.assertIn("live.omega", methods)
        self.assertIn("sweep.progress", methods)
        self.assertIn("sweep.finished", methods)

    def test_the_worked_example_writes_its_figure(self):
        out = os.path.join(self.tmp.name, "omega.png")
        r = subprocess.run(["/usr/bin/python3", os.path.join(ARGS.source_dir, "clients", "python", "example_sweep_plot.py"),
                            "--url", self.daemon.url, "--freq", "60:160:20", "--dwell", "0.5", "-o", out],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out, "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertGreater(os.path.getsize(out), 10000)


def main():
    global ARGS
    p = argparse.ArgumentParser()
    p.add_argument("--daemon", required=True)
    p.add_argument("--source-dir", required=True)
    ARGS, rest = p.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])


if __name__ == "__main__":
    main()
