#!/usr/bin/env python3
"""`rheovaned check --config FILE` on the hardware path (issue 17 item 8): rheovane-rig's virtual
instruments in their own process, a lab config pointed at them. A clean rig passes with one line
per check; a generator left at 50 ohm by another client is named; a calibration that does not
cover [limits] fails with exit 1; --drive needs --yes; --drive --yes moves the plate by about the
amplitude asked and leaves the generator off. Loopback only, each run a few seconds."""
import argparse
import os
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reliability"))
import rigtools  # noqa: E402

ARGS = None


class CheckCommand(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = rigtools.Rig(ARGS.rig, os.path.join(ARGS.source_dir, "scenes", "wire-glass.toml"))
        cls.tmp = tempfile.TemporaryDirectory()

    @classmethod
    def tearDownClass(cls):
        cls.rig.stop()
        cls.tmp.cleanup()

    # The band the virtual shaker's calibration (10-2000 Hz) covers.
    LIMITS = "[limits]\nmin_frequency_hz = 10.0\nmax_frequency_hz = 1000.0\n"

    def config(self, extra=LIMITS, calibration=None):
        text = self.rig.config(os.path.join(self.tmp.name, "runs"), extra=extra)
        if calibration:
            text = "\n".join(f"calibration = {calibration}" if l.startswith("calibration = ") else l
                             for l in text.splitlines()) + "\n"
        path = os.path.join(self.tmp.name, "rheovaned.toml")
        with open(path, "w") as f:
            f.write(text)
        return path

    def check(self, *args, config=None):
        p = subprocess.run([ARGS.daemon, "check", "--config", config or self.config(), "--rest-seconds", "1", *args],
                           capture_output=True, text=True, timeout=60)
        return p.returncode, p.stdout, p.stderr

    def line(self, out, verdict, instrument, what):
        for l in out.splitlines():
            if l.startswith(verdict) and f" {instrument} " in l and f"{what}:" in l:
                return l
        self.fail(f"no '{verdict} {instrument} {what}' line in:\n{out}")

    def generator_output(self):
        fg = rigtools.Scpi(self.rig.endpoints["shaker"])
        try:
            return fg.query(":OUTP1?"), fg.query(":OUTP1:LOAD?")
        finally:
            fg.close()

    def test_clean_rig_passes_one_line_per_check(self):
        rc, out, err = self.check()
        self.assertEqual(rc, 0, out + err)
        self.assertIn("33", self.line(out, "OK", "shaker generator", "identity"))
        self.line(out, "OK", "shaker generator", "setup")
        self.line(out, "OK", "motor supply", "identity")
        self.line(out, "OK", "motor supply", "over-voltage protection")
        self.line(out, "OK", "config", "shaker calibration")
        self.line(out, "OK", "laser", "data rate at rest")
        self.line(out, "OK", "laser", "noise at rest")
        # The virtual encoder ships with scaling off and 0x6001 != 0x6501: the report says which applies.
        self.assertIn("scaling off", self.line(out, "OK", "encoder", "scaling"))
        self.line(out, "OK", "encoder", "TPDO1 rate at rest")
        self.line(out, "SKIP", "shaker + laser", "drive test")
        self.assertIn("0 FAIL", out)
        self.assertEqual(self.generator_output()[0], "0")

    def test_generator_left_at_50_ohm_is_named(self):
        fg = rigtools.Scpi(self.rig.endpoints["shaker"])
        try:
            fg.send(":OUTP1:LOAD 50")
            self.assertEqual(float(fg.query(":OUTP1:LOAD?")), 50.0)
        finally:
            fg.close()
        rc, out, err = self.check()
        self.assertEqual(rc, 0, out + err)  # rheovaned sets High Z itself: a warning, not a failure
        line = self.line(out, "WARN", "shaker generator", "output load as found")
        self.assertIn("50 ohm", line)
        self.assertIn("High Z", line)
        self.assertGreater(float(self.generator_output()[1]), 1e30)  # left at High Z by the check's setup

    def test_calibration_not_covering_the_limits_fails(self):
        rc, out, err = self.check(config=self.config(calibration="[[20.0, 0.01], [200.0, 0.01]]"))
        self.assertEqual(rc, 1, out + err)
        line = self.line(out, "FAIL", "config", "shaker calibration")
        self.assertIn("covers 20-200 Hz but [limits] allows 10-1000 Hz", line)
        self.assertIn("1 FAIL", out)

    def test_drive_needs_yes_and_moves_nothing_without_it(self):
        rc, out, err = self.check("--drive")
        self.assertEqual(rc, 1, out + err)
        self.assertIn("--yes", self.line(out, "FAIL", "shaker + laser", "drive test"))
        self.assertEqual(self.generator_output()[0], "0")

    def test_drive_compares_the_laser_with_the_calibration_and_ends_off(self):
        rc, out, err = self.check("--drive", "--yes")
        self.assertEqual(rc, 0, out + err)
        line = self.line(out, "OK", "shaker + laser", "drive test")
        self.assertIn("60 Hz", line)
        self.assertEqual(self.generator_output()[0], "0")

    def test_encoder_at_the_wrong_node_is_named_and_fails(self):
        text = open(self.config()).read().replace(f"node = {self.rig.info['encoder']['node']}", "node = 9")
        path = os.path.join(self.tmp.name, "wrong-node.toml")
        with open(path, "w") as f:
            f.write(text)
        rc, out, err = self.check(config=path)
        self.assertEqual(rc, 1, out + err)
        line = self.line(out, "FAIL", "encoder", "setup (0x1000, scaling, TPDO1, rate)")
        self.assertIn("#node9", line)
        self.assertIn("SDO read 1000:00", line)
        self.line(out, "OK", "shaker generator", "setup")  # the other instruments are still checked

    def test_config_without_rig_section_is_refused(self):
        path = os.path.join(self.tmp.name, "norig.toml")
        with open(path, "w") as f:
            f.write('[log]\nlevel = "info"\n')
        rc, out, err = self.check(config=path)
        self.assertEqual(rc, 2, out + err)
        self.assertIn("no [rig] section", out)


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    for a in ("--daemon", "--rig", "--source-dir"):
        p.add_argument(a, required=True)
    ARGS, rest = p.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
