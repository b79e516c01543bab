#!/usr/bin/env python3
"""HDF5 write failures through the real daemon on the emulated steel rig: a clear error, the rig
safe, nothing that was written lost, the daemon still serving and exiting 0 on SIGTERM.

  RunsDirGone:     the runs directory replaced by a file after start (as root a chmod cannot make
                   it unwritable): the next sweep ends failed naming the directory.
  FileSizeLimit:   RLIMIT_FSIZE (ulimit -f) reached mid-run: the daemon survives (SIGXFSZ is
                   ignored, the write gets EFBIG), the run ends failed with the reason, the points
                   written before the limit are still readable, and no file claims to be complete.
Usage: storage_failure_test.py --daemon RHEOVANED --source-dir DIR [unittest args, e.g. RunsDirGone]"""
import argparse
import os
import resource
import subprocess
import sys
import tempfile
import unittest

import h5py

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import DaemonProcess, rpc, wait_for  # noqa: E402

ARGS = None
SWEEP = {"amplitude_mm": 0.026, "start_hz": 60, "stop_hz": 200, "step_hz": 20, "dwell_s": 2, "settle_s": 0.5}




class Daemon(DaemonProcess):
    """rheovaned on the steel surrogate, optionally under a file-size limit (bytes)."""

    def __init__(self, runs, fsize=None):
        def limit():
            if fsize:
                resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
        scene = os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")
        self.proc = subprocess.Popen([ARGS.daemon, "--emulate", scene, "--port", "0", "--runs-dir", runs,
                                      "--log-level", "warn"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, preexec_fn=limit)
        self.await_listening()


def ended_run(url, run_id):
    def done():
        s = rpc(url, "sweep.status")["result"]
        return s if s.get("state") != "running" and s.get("rig_state") == "idle" else None
    wait_for("the run to end and the rig to be idle", done)
    return rpc(url, "run.get", {"id": run_id})


def rig_safe(test, url):
    r = rpc(url, "rig.status")["result"]
    test.assertFalse(r["shaker"]["output_on"], r)
    test.assertFalse(r["motor"]["output_on"], r)


class RunsDirGone(unittest.TestCase):
    def test_a_runs_directory_that_cannot_be_written_fails_the_run_clearly_and_leaves_the_rig_safe(self):
        with tempfile.TemporaryDirectory(prefix="rheovane-nodir-") as tmp:
            runs = os.path.join(tmp, "runs")
            d = Daemon(runs)
            try:
                os.rename(runs, runs + ".moved")
                with open(runs, "w"):
                    pass  # a file where the directory was
                run_id = rpc(d.url, "sweep.start", {"amplitude_mm": 0.026, "frequencies_hz": [100, 120],
                                                    "dwell_s": 1})["result"]["run_id"]
                status = ended_run(d.url, run_id)
                run = status["result"] if "result" in status else rpc(d.url, "sweep.status")["result"]["run"]
                self.assertEqual(run.get("state"), "failed", run)
                self.assertIn(runs, run["message"], "the message names the directory")
                rig_safe(self, d.url)
                self.assertIn("result", rpc(d.url, "rig.status"), "the daemon keeps serving")
            finally:
                self.assertEqual(d.stop(), 0)


class FileSizeLimit(unittest.TestCase):
    def test_a_file_size_limit_mid_run_fails_the_run_keeps_the_points_and_the_daemon(self):
        with tempfile.TemporaryDirectory(prefix="rheovane-fsize-") as tmp:
            runs = os.path.join(tmp, "runs")
            d = Daemon(runs, fsize=300_000)  # about four points of this sweep
            try:
                run_id = rpc(d.url, "sweep.start", SWEEP)["result"]["run_id"]
                got = ended_run(d.url, run_id)
                self.assertIsNone(d.proc.poll(), f"the daemon died (exit {d.proc.returncode})")
                # A run whose file could not be written whole has no .h5: sweep.status keeps its record.
                run = got["result"] if "result" in got else rpc(d.url, "sweep.status")["result"]["run"]
                self.assertEqual(run["state"], "failed", {k: run.get(k) for k in ("state", "message")})
                self.assertTrue("File too large" in run["message"] or "EFBIG" in run["message"] or
                                "file size" in run["message"].lower(), run["message"])
                rig_safe(self, d.url)
            finally:
                rc = d.stop()
            self.assertEqual(rc, 0, "exit on SIGTERM after the failed write")
            files = os.listdir(runs)
            self.assertFalse(any(f.endswith(".h5") for f in files),
                             f"a failed write must not be renamed to a complete .h5: {files}")
            part = [f for f in files if f.endswith(".h5.part")]
            self.assertEqual(len(part), 1, files)
            with h5py.File(os.path.join(runs, part[0]), "r") as f:
                self.assertGreaterEqual(len(f["entry/points"]), 3, "the points written before the limit are kept")


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--daemon", required=True)
    p.add_argument("--source-dir", required=True)
    ARGS, rest = p.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])
