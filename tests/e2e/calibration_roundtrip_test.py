#!/usr/bin/env python3
"""The shaker's calibration round trip on the wire scene (issue 12 item 4): the virtual shaker
has a resonance (450 Hz, Q 3) and a roll-off (1.5 kHz) while the driver starts with a flat table
typed in by hand; `rheovane calibrate` measures the real table with the laser and writes it
(with uncertainty and date) to <runs_dir>/shaker-calibration.toml; that table is the virtual
shaker's transfer function from 100 to 650 Hz (within its errors + 5 %; 15 % next to the laser's
Nyquist frequency) and
peaks at its resonance;
after a restart rheovaned drives with it and
refuses sweeps outside the band it covers, naming the band. Real drivers over OS transports in real time: run
alone. Talks to 127.0.0.1 only.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import tomllib
import unittest
import urllib.request

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reliability"))
from rheovane_testlib import EmulatedDaemon, auth_headers  # noqa: E402
import rigtools  # noqa: E402

ARGS = None


def transfer(f, g0=0.010, fr=450.0, q=3.0, fc=1500.0):
    x = f / fr
    return g0 / math.sqrt((1 - x * x) ** 2 + (x / q) ** 2) / math.sqrt(1 + (f / fc) ** 2)


def rpc(daemon, method, params):
    req = urllib.request.Request(daemon.url + "/rpc", data=json.dumps(
        {"jsonrpc": "2.0", "id": 1, "method": method, "params": params}).encode(), headers=auth_headers(daemon.url))
    return json.loads(urllib.request.urlopen(req, timeout=30).read())


class CalibrationRoundTrip(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="rheovane-calibration-")
        self.runs = os.path.join(self.tmp.name, "runs")
        self.scene = os.path.join(ARGS.source_dir, "scenes", "wire-shaker-resonance.toml")

    def tearDown(self):
        self.tmp.cleanup()

    def cli(self, daemon, *args):
        return subprocess.run([ARGS.cli, "--url", daemon.url, *args], capture_output=True, text=True, timeout=240)

    def test_calibrate_recovers_the_transfer_function_and_is_used_after_a_restart(self):
        daemon = EmulatedDaemon(ARGS.daemon, self.scene, self.runs)
        try:
            r = self.cli(daemon, "calibrate", "--freq", "750", "--repeats", "1")
            self.assertEqual(r.returncode, 2, r.stderr + r.stdout)
            self.assertIn("750 Hz is at half (the Nyquist frequency) of the laser's 1500 Hz scan rate", r.stderr + r.stdout)
            r = self.cli(daemon, "calibrate", "--freq", "500", "--repeats", "1")
            self.assertEqual(r.returncode, 2, r.stderr + r.stdout)
            self.assertIn("second harmonic aliases onto the drive", r.stderr + r.stdout)
            # 375, 500 and 750 Hz fold the plate's harmonics (or its phase) onto the drive at 1500 Hz scans.
            freqs = ",".join(str(f) for f in range(100, 801, 50) if f not in (500, 750))
            r = self.cli(daemon, "calibrate", "--freq", freqs, "--repeats", "2", "--dwell", "0.5",
                         "--settle", "0.3")
            self.assertEqual(r.returncode, 0, r.stderr + r.stdout)
            self.assertIn("shaker calibration", r.stdout)
        finally:
            self.assertEqual(daemon.stop(), 0)
        path = os.path.join(self.runs, "shaker-calibration.toml")
        with open(path, "rb") as f:
            table = tomllib.load(f)
        self.assertTrue(table["date"].startswith("20"), table)
        self.assertIn("laser", table["method"])
        rows = table["points"]
        self.assertEqual(len(rows), 13)
        self.assertTrue(all(err > 0 for _, _, err in rows), rows)
        # The table is the virtual shaker's transfer function, within 4 of its errors + 5 % up to
        # 650 Hz (the wire laser reads the model's record a fixed lag behind, at its own sample
        # instants; before, it read the newest sample held over and lost 70 % at 800 Hz). Next to
        # the 750 Hz Nyquist frequency of the 1500 Hz laser it reads 7-8 % low (700, 800 Hz): 15 %
        # there; 750 Hz itself is refused (the lock-in cannot tell amplitude from phase).
        for f, g, e in rows:
            print(f"{f:6.0f} Hz  measured {g:.5f} +- {e:.5f}  true {transfer(f):.5f}  ratio {g / transfer(f):.3f}", flush=True)
            slack = 0.05 if f <= 650 else 0.15
            self.assertLess(abs(g - transfer(f)), 4 * e + slack * transfer(f), (f, g, e, transfer(f)))
        peak = max(rows, key=lambda r: r[1])[0]
        self.assertTrue(300 <= peak <= 550, rows)
        daemon = EmulatedDaemon(ARGS.daemon, self.scene, self.runs)
        try:
            r = rpc(daemon, "sweep.start", {"amplitude_mm": 0.01, "frequencies_hz": [900]})
            self.assertEqual(r["error"]["code"], -32602, r)
            self.assertIn("outside the shaker calibration, which covers [100, 800] Hz", r["error"]["message"])
            st = rpc(daemon, "calibration.status", {})["result"]
            self.assertEqual(st["covered_hz"], [100, 800])
            self.assertTrue(st["driving_table"].startswith("measured " + table["date"]), st)
            # A sweep inside the band runs on the measured table.
            r = self.cli(daemon, "sweep", "--amplitude-mm", "0.01", "--freq", "150,200", "--dwell", "0.3",
                         "--settle", "0.2", "--motor-voltage", "0")
            self.assertEqual(r.returncode, 0, r.stderr)
        finally:
            self.assertEqual(daemon.stop(), 0)

    def test_a_calibration_plan_in_the_queue_writes_the_table(self):
        daemon = EmulatedDaemon(ARGS.daemon, self.scene, self.runs)
        try:
            r = self.cli(daemon, "queue", "add", "--calibration", "--freq", "750")
            self.assertEqual(r.returncode, 2, r.stderr)  # refused at queue.add, not when its turn comes
            self.assertIn("Nyquist", r.stderr)
            r = self.cli(daemon, "queue", "add", "--calibration", "--freq", "100,300,450", "--amplitude-mm", "0.01",
                         "--repeats", "2", "--dwell", "0.5", "--settle", "0.3")
            self.assertEqual(r.returncode, 0, r.stderr)
            qid = r.stdout.strip()
            self.assertEqual(rpc(daemon, "queue.get", {"id": qid})["result"]["kind"], "calibration")
            self.assertEqual(self.cli(daemon, "queue", "start").returncode, 0)
            item = rigtools.wait_for("the calibration plan's end", lambda: (
                lambda i: i if i["state"] in ("complete", "failed", "aborted") else None)(
                rpc(daemon, "queue.get", {"id": qid})["result"]), 120, 0.2)
            self.assertEqual(item["state"], "complete", item)
            self.assertEqual(len(item["run_ids"]), 1)
            self.assertEqual([row[0] for row in item["result"]["points"]], [100, 300, 450])
            for f_hz, g, e in item["result"]["points"]:
                self.assertLess(abs(g - transfer(f_hz)), 4 * e + 0.05 * transfer(f_hz), (f_hz, g, e))
            self.assertTrue(os.path.exists(os.path.join(self.runs, "shaker-calibration.toml")))
        finally:
            self.assertEqual(daemon.stop(), 0)

    def test_the_lab_rig_calibrates_into_the_file_its_config_names(self):
        """The lab's path: rheovaned --config with a [rig] section (the virtual instruments in a
        process of their own stand in for the lab's) and [rig.shaker] calibration_file."""
        if not ARGS.rig:
            self.skipTest("no rheovane-rig")
        rig = rigtools.Rig(ARGS.rig, self.scene)
        os.makedirs(self.runs)
        cal_file = os.path.join(self.tmp.name, "shaker-calibration.toml")
        config = os.path.join(self.tmp.name, "lab.toml")
        with open(config, "w") as f:
            f.write(rig.config(self.runs).replace('dialect = "keysight-33500b"\n',
                                                  f'dialect = "keysight-33500b"\ncalibration_file = "{cal_file}"\n'))
        try:
            d = rigtools.Daemon(ARGS.daemon, ["--config", config])
            try:
                st = d.call("calibration.status")
                self.assertTrue(st["driving_table"].startswith("typed in: " + config), st)
                r = subprocess.run([ARGS.cli, "--url", d.url, "calibrate", "--freq", "100:400:100", "--repeats", "2",
                                    "--dwell", "0.5"], capture_output=True, text=True, timeout=240)
                self.assertEqual(r.returncode, 0, r.stderr + r.stdout)
            finally:
                self.assertEqual(d.stop()[0], 0)
            with open(cal_file, "rb") as f:
                rows = tomllib.load(f)["points"]
            self.assertEqual([row[0] for row in rows], [100, 200, 300, 400])
            for f_hz, g, e in rows:
                self.assertLess(abs(g - transfer(f_hz)), 4 * e + 0.05 * transfer(f_hz), (f_hz, g, e))
            d = rigtools.Daemon(ARGS.daemon, ["--config", config])  # the driver reads the file at start
            try:
                st = d.call("calibration.status")
                self.assertTrue(st["driving_table"].startswith("measured "), st)
                self.assertEqual(st["covered_hz"], [100, 400])
                with self.assertRaisesRegex(RuntimeError, "outside the shaker calibration, which covers \\[100, 400\\] Hz"):
                    d.call("sweep.start", {"amplitude_mm": 0.01, "frequencies_hz": [500]})
            finally:
                self.assertEqual(d.stop()[0], 0)
        finally:
            rig.stop()


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--daemon", required=True)
    parser.add_argument("--cli", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--rig", help="rheovane-rig, for the lab-rig case")
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest)
