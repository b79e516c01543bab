#!/usr/bin/env python3
"""Runs survive the daemon's death (issue 10 item 6): kill -9 of rheovaned at 20 moments spread
over a sweep (a paced surrogate scene, so the moments fall in settle, dwell and storage writes),
and each time the next daemon recovers the run as interrupted with every point sweep.status had
reported done, seen through run.get and in the .h5 file with h5py."""
import argparse
import os
import re
import sys
import tempfile
import time
import unittest

import h5py

import rigtools

ARGS = None
TRIALS = 20
SWEEP = {"material": "glass", "amplitude_mm": 0.05, "frequencies_hz": [40, 60, 80, 100, 120, 140],
         "settle_s": 0.3, "dwell_s": 0.6}


def paced_scene(source_dir, tmp):
    with open(os.path.join(source_dir, "scenes", "surrogate-glass.toml")) as f:
        text = re.sub(r"(?m)^pace\s*=.*$", "pace = 1.0", f.read())
    path = os.path.join(tmp, "surrogate-glass-paced.toml")
    with open(path, "w") as f:
        f.write(text)
    return path


class KillDuringSweep(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.runs = os.path.join(self.tmp.name, "runs")
        self.scene = paced_scene(ARGS.source_dir, self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def start_daemon(self):
        return rigtools.Daemon(ARGS.daemon, ["--emulate", self.scene, "--runs-dir", self.runs, "--log-level", "warn"])

    def check_recovered(self, d, run_id, reported):
        if not any(r["id"] == run_id for r in d.call("run.list")["runs"]):
            # Killed in the few ms between sweep.start's answer and the creation of the run's file:
            # nothing was done, nothing is there (and nothing is left half-made).
            self.assertEqual(reported, [], f"{run_id}: points reported done, and no run recovered")
            self.assertEqual([n for n in os.listdir(self.runs) if run_id in n], [])
            return 0
        run = d.call("run.get", {"id": run_id})
        self.assertEqual(run["state"], "interrupted", run_id)
        self.assertEqual(run["message"], "daemon ended without closing the run")
        got = {(p["index"], p["frequency_hz"]) for p in run["points"]}
        for p in reported:
            self.assertIn((p["index"], p["frequency_hz"]), got, f"{run_id}: point {p['index']} reported done, not recovered")
        by_index = {p["index"]: p for p in run["points"]}
        for p in reported:
            if p["omega_rad_s"] is not None:
                self.assertAlmostEqual(by_index[p["index"]]["omega_rad_s"], p["omega_rad_s"], places=9)
        with h5py.File(os.path.join(self.runs, run_id + ".h5"), "r") as f:
            self.assertEqual(f["entry/status"][()].decode(), "interrupted")
            for p in reported:
                g = f[f"entry/points/point_{p['index']:03d}"]
                self.assertEqual(len(g["theta/value"]), p["theta_samples"], f"{run_id} point {p['index']}")
                self.assertEqual(len(g["dz/value"]), p["dz_samples"], f"{run_id} point {p['index']}")
        return len(run["points"])

    def part_readable(self, run_id, reported):
        """Informative: does HDF5 alone (the .part, before recovery) hold every reported point?"""
        try:
            with h5py.File(os.path.join(self.runs, run_id + ".h5.part"), "r") as f:
                return all(f"point_{p['index']:03d}" in f["entry/points"] for p in reported)
        except Exception:
            return False

    def test_every_point_reported_done_survives_kill9(self):
        d = self.start_daemon()
        pending = None  # (run id, points reported done) of the run killed last
        readable = 0
        npoints = len(SWEEP["frequencies_hz"])
        for k in range(TRIALS):
            # The moments are set by the sweep's own progress (so a clock that runs fast or slow
            # does not bunch them): once `target` points are done, `offset` s into the next one,
            # which puts them in its settle, its dwell and the storage write of the point before.
            target, offset = k * npoints // TRIALS, (k % 4) * 0.15
            if pending:
                n = self.check_recovered(d, *pending)
                print(f"trial {k - 1}: {len(pending[1])} points reported done, {n} recovered")
            run_id = d.call("sweep.start", SWEEP)["run_id"]
            hit, deadline = None, time.monotonic() + 60
            while hit is None or time.monotonic() - hit < offset:
                self.assertLess(time.monotonic(), deadline, f"trial {k}: {target} points never done")
                status = d.call("sweep.status")
                if hit is None and status["progress"]["done"] >= target:
                    hit = time.monotonic()
                time.sleep(0.01)
            status = d.call("sweep.status")
            d.kill9()
            self.assertEqual(status["state"], "running", f"trial {k}: the sweep ended before the kill")
            reported = status["run"]["points"]
            readable += self.part_readable(run_id, reported)
            pending = (run_id, reported)
            d = self.start_daemon()
        n = self.check_recovered(d, *pending)
        print(f"trial {TRIALS - 1}: {len(pending[1])} points reported done, {n} recovered")
        print(f"the .part alone held every reported point in {readable} of {TRIALS} kills")
        rc, err = d.stop()
        self.assertEqual(rc, 0, err)
        # the daemon's own journals (audit.jsonl, deadman.jsonl) live there too; no .part or run journal may stay
        self.assertEqual([n for n in os.listdir(self.runs) if not n.endswith((".h5", ".jsonl"))], [])


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    for a in ("--daemon", "--cli", "--rig", "--guard", "--source-dir"):
        p.add_argument(a, required=True)
    ARGS, rest = p.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
