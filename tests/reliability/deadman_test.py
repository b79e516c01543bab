#!/usr/bin/env python3
"""The dead-man on the hardware path (issue 10 item 5): rheovane-rig's virtual instruments in their
own process, rheovaned pointed at them with a [rig] config, kill -9 of rheovaned mid-sweep; a
separate SCPI client must then read the generator's OUTP? as 0 and the supply's output as OFF
within 2 s. The restarted daemon recovers the run as interrupted with the guard's reason, and a
clean stop leaves the guard quiet."""
import argparse
import os
import subprocess
import sys
import tempfile
import time
import unittest

import h5py

import rigtools

ARGS = None
SWEEP = {"material": "glass", "amplitude_mm": 0.05, "frequencies_hz": [40, 60, 80, 100, 120, 140],
         "settle_s": 0.3, "dwell_s": 1.0}


def guard_pids(daemon_pid):
    """The rheovane-guard processes started by this daemon (its pid is on their command line)."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                args = f.read().split(b"\0")
        except OSError:
            continue
        if args and args[0].endswith(b"rheovane-guard") and b"--daemon-pid" in args and \
                args[args.index(b"--daemon-pid") + 1] == str(daemon_pid).encode():
            pids.append(int(entry))
    return pids


class DeadMan(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.runs = os.path.join(self.tmp.name, "runs")
        self.rig = rigtools.Rig(ARGS.rig, os.path.join(ARGS.source_dir, "scenes", "wire-glass.toml"))
        self.config = os.path.join(self.tmp.name, "lab.toml")
        with open(self.config, "w") as f:
            f.write(self.rig.config(self.runs, guard=ARGS.guard))

    def tearDown(self):
        self.rig.stop()
        self.tmp.cleanup()

    def start_daemon(self):
        return rigtools.Daemon(ARGS.daemon, ["--config", self.config])

    def test_kill9_mid_sweep_switches_outputs_off_within_2s(self):
        d = self.start_daemon()
        run_id = d.call("sweep.start", SWEEP)["run_id"]
        # Mid-sweep: a point done and the next one driving the shaker and the motor.
        rigtools.wait_for("a point done", lambda: d.call("sweep.status")["progress"]["done"] >= 1, 30)
        fg, psu = rigtools.Scpi(self.rig.endpoints["shaker"]), rigtools.Scpi(self.rig.endpoints["supply"])
        rigtools.wait_for("outputs on", lambda: fg.query(":OUTP1?") == "1" and psu.query(":OUTP? CH1") == "ON", 10)
        done = d.call("sweep.status")["progress"]["done"]
        killed = d.kill9()
        off_fg = rigtools.wait_for("generator OUTP? 0", lambda: fg.query(":OUTP1?") == "0" and time.monotonic(), 2.0, 0.005)
        off_psu = rigtools.wait_for("supply OFF", lambda: psu.query(":OUTP? CH1") == "OFF" and time.monotonic(), 2.0, 0.005)
        print(f"kill -9 -> generator off {1e3 * (off_fg - killed):.0f} ms, supply off {1e3 * (off_psu - killed):.0f} ms")
        fg.close()
        psu.close()
        line = rigtools.wait_for("the guard's report line", lambda: rigtools.guard_lines(self.runs), 5)[-1]
        self.assertEqual(line["event"], "daemon_died")
        self.assertTrue(line["all_off"], line)
        self.assertTrue(line["shaker"]["off"] and line["supply"]["off"], line)

        # The next daemon recovers the run: interrupted, the guard's reason, every point reported done.
        d = self.start_daemon()
        run = d.call("run.get", {"id": run_id})
        self.assertEqual(run["state"], "interrupted")
        self.assertIn("dead-man guard switched the outputs off", run["message"])
        self.assertGreaterEqual(len(run["points"]), done)
        cli = subprocess.run([ARGS.cli, "--url", d.url, "runs"], capture_output=True, text=True, timeout=20)
        self.assertEqual(cli.returncode, 0, cli.stderr)
        self.assertIn(run_id, cli.stdout)
        self.assertIn("interrupted: rheovaned (pid", cli.stdout)
        with h5py.File(os.path.join(self.runs, run_id + ".h5"), "r") as f:
            self.assertEqual(f["entry/status"][()].decode(), "interrupted")
            self.assertGreaterEqual(len(f["entry/points"]), done)
            self.assertGreater(len(f["entry/points/point_000/theta/value"]), 0)
        self.assertFalse(os.path.exists(os.path.join(self.runs, run_id + ".h5.part")))

        # A clean stop: the daemon makes the rig safe itself and the guard leaves without acting.
        lines_before = len(rigtools.guard_lines(self.runs))
        rc, err = d.stop()
        self.assertEqual(rc, 0, err)
        self.assertIn("dead-man guard (pid", err)
        self.assertEqual(len(rigtools.guard_lines(self.runs)), lines_before, err)

    def test_outputs_switched_off_at_start(self):
        # A rig left driving (by hand, or by a daemon that died without a guard): the daemon's
        # first act is to switch both outputs off.
        fg, psu = rigtools.Scpi(self.rig.endpoints["shaker"]), rigtools.Scpi(self.rig.endpoints["supply"])
        for cmd in (":SOUR1:FREQ 50", ":SOUR1:VOLT 1", ":OUTP1 ON"):
            fg.send(cmd)
        for cmd in (":SOUR1:VOLT 2", ":OUTP CH1,ON"):
            psu.send(cmd)
        rigtools.wait_for("outputs on", lambda: fg.query(":OUTP1?") == "1" and psu.query(":OUTP? CH1") == "ON", 5)
        d = self.start_daemon()
        self.assertEqual((fg.query(":OUTP1?"), psu.query(":OUTP? CH1")), ("0", "OFF"))
        fg.close()
        psu.close()
        rc, err = d.stop()
        self.assertEqual(rc, 0, err)
        self.assertIn("at start: shaker output off (confirmed by readback", err)

    def test_guard_that_ends_is_started_again(self):
        d = self.start_daemon()
        first = rigtools.wait_for("the guard", lambda: guard_pids(d.proc.pid), 5)
        self.assertEqual(len(first), 1, first)
        os.kill(first[0], 9)  # the guard rheovaned started for this test
        rigtools.wait_for("a new guard", lambda: [p for p in guard_pids(d.proc.pid) if p != first[0]], 10, 0.05)
        rc, err = d.stop()
        self.assertEqual(rc, 0, err)
        self.assertIn("ended (signal 9) while rheovaned runs: starting a new one", err)

if __name__ == "__main__":
    p = argparse.ArgumentParser()
    for a in ("--daemon", "--cli", "--rig", "--guard", "--source-dir"):
        p.add_argument(a, required=True)
    ARGS, rest = p.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
