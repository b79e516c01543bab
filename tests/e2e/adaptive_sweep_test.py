#!/usr/bin/env python3
"""An adaptive sweep through the daemon and the CLI (issue 12 item 2), on the emulated steel
rig at pace 0: `rheovane sweep --adaptive f1,f2 --tolerance-hz f1=2,f2=5 --freq 60:480` finds f1
and f2 within their tolerances in far fewer points than a grid, prints why it stopped, and the
run file (read back with h5py) says why each point was chosen. A typo in the adaptive object is
refused naming the key meant. Talks to 127.0.0.1 only.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import unittest
import urllib.request

import h5py

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import EmulatedDaemon, auth_headers  # noqa: E402

ARGS = None
# The surrogate's own f1 (0.1 omega_max) and f2 (0.5 omega_max) for steel at A = 0.026 mm.
TRUTH_F1, TRUTH_F2 = 99.30, 342.57


class AdaptiveThroughTheDaemon(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="rheovane-adaptive-")
        scene = os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")
        cls.daemon = EmulatedDaemon(ARGS.daemon, scene, os.path.join(cls.tmp.name, "runs"))

    @classmethod
    def tearDownClass(cls):
        rc = cls.daemon.stop()
        cls.tmp.cleanup()
        assert rc == 0, f"daemon exited with {rc} on SIGTERM"

    def cli(self, *args):
        return subprocess.run([ARGS.cli, "--url", self.daemon.url, *args], capture_output=True, text=True, timeout=120)

    def test_finds_f1_and_f2_and_says_why_for_each_point(self):
        r = self.cli("sweep", "--amplitude-mm", "0.026", "--freq", "60:480", "--adaptive", "f1,f2",
                     "--tolerance-hz", "f1=2,f2=5", "--max-points", "40")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("adaptive: stopped (tolerance)", r.stdout)
        r = self.cli("--json", "runs")
        self.assertEqual(r.returncode, 0, r.stderr)
        listed = json.loads(r.stdout)
        runs = listed["runs"] if isinstance(listed, dict) else listed
        run_file = runs[0]["file"]
        with h5py.File(run_file, "r") as f:
            reasons = [x.decode() if isinstance(x, bytes) else x for x in f["entry/data/reason"][()]]
            outcome = json.loads(f["entry/adaptive"][()].decode())
            f1 = float(f["entry/transitions/f1"][()][0])
            f2 = float(f["entry/transitions/f2"][()][0])
            plan = json.loads(f["entry/plan"][()].decode())
        self.assertEqual(plan["adaptive"]["tolerance_hz"], {"f1": 2.0, "f2": 5.0})
        self.assertEqual(len(reasons), outcome["points"])
        self.assertLess(len(reasons), 40)
        coarse = 8  # the coarse pass of a range without a step (daemon/src/api.cpp)
        self.assertTrue(all(x.startswith("coarse pass") for x in reasons[:coarse]), reasons)
        self.assertTrue(all(x.startswith(("secant step", "bisect", "repeat")) for x in reasons[coarse:]), reasons)
        self.assertLess(abs(f1 - TRUTH_F1), 4.0, outcome)
        self.assertLess(abs(f2 - TRUTH_F2), 10.0, outcome)
        self.assertTrue(all(t["status"] == "found" for t in outcome["targets"]), outcome)

    def test_a_typo_in_the_adaptive_object_is_refused_naming_the_key(self):
        body = {"amplitude_mm": 0.026, "start_hz": 60, "stop_hz": 480,
                "adaptive": {"targets": ["f1"], "tolerence_hz": 2}}
        req = urllib.request.Request(self.daemon.url + "/rpc", data=json.dumps(
            {"jsonrpc": "2.0", "id": 1, "method": "sweep.start", "params": body}).encode(),
            headers=auth_headers(self.daemon.url))
        r = json.loads(urllib.request.urlopen(req, timeout=10).read())
        self.assertEqual(r["error"]["code"], -32602, r)
        self.assertIn("did you mean 'tolerance_hz'", r["error"]["message"])

    def test_adaptive_options_without_adaptive_are_refused(self):
        r = self.cli("sweep", "--amplitude-mm", "0.026", "--freq", "60:480:20", "--tolerance-hz", "2")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("go with --adaptive", r.stderr)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--daemon", required=True)
    parser.add_argument("--cli", required=True)
    parser.add_argument("--source-dir", required=True)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest)
