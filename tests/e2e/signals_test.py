#!/usr/bin/env python3
"""What a user does to a running sweep, against the real rheovaned and CLI on a real-time
(pace 1) surrogate scene, so that a sweep certainly lasts while it is interrupted:
SIGTERM and SIGINT to rheovaned (the sweep aborted, its file closed as aborted, exit 0), Ctrl-C
in `rheovane sweep` and `rheovane abort` from another shell (the CLI exits 5, the rig is off),
and concurrent clients on one daemon (exactly one sweep.start wins, the others get -32000 busy,
reads all answer). Every wait polls the daemon with a deadline. Talks to 127.0.0.1 only."""
import argparse
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import h5py

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import EmulatedDaemon, rpc, wait_for  # noqa: E402

ARGS = None
LONG_SWEEP = {"amplitude_mm": 0.026, "start_hz": 60, "stop_hz": 300, "step_hz": 20, "dwell_s": 3, "settle_s": 0.2}




def paced_scene(tmp):
    with open(os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")) as f:
        text = f.read()
    lines = ["pace = 1.0" if line.startswith("pace =") else line for line in text.splitlines()]
    assert "pace = 1.0" in lines, "surrogate-steel.toml has no 'pace =' line to replace"
    path = os.path.join(tmp, "paced-steel.toml")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path


def sweep_running(url):
    """sweep.status while a sweep runs: {state, rig_state, progress {done, total}, run {id, ...}}."""
    s = rpc(url, "sweep.status")["result"]
    return s if s.get("state") == "running" and s.get("run", {}).get("id") else None


def await_cli_progress(p, timeout_s=20.0):
    """Reads the sweeping CLI's stderr until its first progress line: the CLI installs its Ctrl-C
    handler after printing "sweep started" and before its first progress line (a SIGINT in
    between would kill it outright). Returns the lines read."""
    lines, until = [], time.monotonic() + timeout_s
    while time.monotonic() < until:
        ready, _, _ = select.select([p.stderr], [], [], max(0.0, until - time.monotonic()))
        if not ready:
            break
        line = p.stderr.readline()
        if not line:
            break
        lines.append(line)
        if not line.startswith(("sweep started", "note:")):
            return lines
    raise AssertionError(f"no progress line from the CLI in {timeout_s} s: {lines}")


def rig_off(url):
    r = rpc(url, "rig.status")["result"]
    return not r["shaker"]["output_on"] and not r["motor"]["output_on"] and r["state"] == "idle"


class SignalsAndClients(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="rheovane-signals-")
        self.runs = os.path.join(self.tmp.name, "runs")
        self.scene = paced_scene(self.tmp.name)
        self.daemon = EmulatedDaemon(ARGS.daemon, self.scene, self.runs, stop_timeout_s=10)
        self.stopped = False

    def tearDown(self):
        if not self.stopped:
            self.assertEqual(self.daemon.stop(), 0)
        self.tmp.cleanup()

    def cli(self, *args, **kw):
        return [ARGS.cli, "--url", self.daemon.url, *args]

    def run_file_state(self, run_id):
        path = os.path.join(self.runs, run_id + ".h5")
        self.assertTrue(os.path.exists(path), f"{path} missing: {os.listdir(self.runs)}")
        self.assertFalse(os.path.exists(path + ".part"))
        with h5py.File(path, "r") as f:
            status = f["entry/status"][()]
            return status.decode() if isinstance(status, bytes) else str(status)

    def test_sigterm_and_sigint_to_the_daemon_abort_the_sweep_close_its_file_and_exit_0(self):
        for sig in (signal.SIGTERM, signal.SIGINT):
            with self.subTest(signal=sig.name):
                if sig == signal.SIGINT:
                    self.daemon = EmulatedDaemon(ARGS.daemon, self.scene, self.runs, stop_timeout_s=10)
                run_id = rpc(self.daemon.url, "sweep.start", LONG_SWEEP)["result"]["run_id"]
                wait_for("the first point done",
                         lambda: (sweep_running(self.daemon.url) or {}).get("progress", {}).get("done"))
                t0 = time.monotonic()
                self.daemon.proc.send_signal(sig)
                rc = self.daemon.proc.wait(timeout=10)
                took = time.monotonic() - t0
                self.stopped = True
                self.assertEqual(rc, 0, self.daemon.proc.stderr.read())
                # The 3 s point is cut short: the daemon does not wait for the sweep (8 points left).
                self.assertLess(took, 5.0, "shutdown waited for the sweep instead of aborting it")
                self.assertEqual(self.run_file_state(run_id), "aborted")

    def test_ctrl_c_in_the_cli_aborts_the_sweep_and_exits_5(self):
        p = subprocess.Popen(self.cli("sweep", "--amplitude-mm", "0.026", "--freq", "60,80,100,120,140",
                                      "--dwell", "3", "--settle", "0.2"),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            run = wait_for("the CLI's sweep running", lambda: sweep_running(self.daemon.url))
            await_cli_progress(p)
            p.send_signal(signal.SIGINT)
            out, err = p.communicate(timeout=15)
        finally:
            if p.poll() is None:
                p.kill()
        self.assertEqual(p.returncode, 5, err)
        self.assertIn("aborting the sweep", err)
        wait_for("the rig off and idle", lambda: rig_off(self.daemon.url))
        got = rpc(self.daemon.url, "run.get", {"id": run["run"]["id"]})["result"]
        self.assertEqual(got["state"], "aborted")
        self.assertLess(len(got["points"]), 5)

    def test_rheovane_abort_from_another_shell_ends_the_sweep_and_the_sweeping_cli_exits_5(self):
        p = subprocess.Popen(self.cli("sweep", "--amplitude-mm", "0.026", "--freq", "60,80,100,120,140",
                                      "--dwell", "3", "--settle", "0.2"),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            run = wait_for("the CLI's sweep running", lambda: sweep_running(self.daemon.url))
            a = subprocess.run(self.cli("abort"), capture_output=True, text=True, timeout=30)
            self.assertEqual(a.returncode, 0, a.stderr)
            out, err = p.communicate(timeout=15)
        finally:
            if p.poll() is None:
                p.kill()
        self.assertEqual(p.returncode, 5, err)
        wait_for("the rig off and idle", lambda: rig_off(self.daemon.url))
        self.assertEqual(rpc(self.daemon.url, "run.get", {"id": run["run"]["id"]})["result"]["state"], "aborted")
        again = subprocess.run(self.cli("abort"), capture_output=True, text=True, timeout=30)
        self.assertEqual(again.returncode, 4, "abort with no sweep running is a refusal (-32003): " + again.stderr)

    def test_concurrent_clients_one_start_wins_the_others_are_busy_and_reads_all_answer(self):
        n = 8
        barrier = threading.Barrier(2 * n)
        starts, reads, errors = [], [], []

        def start():
            barrier.wait()
            try:
                starts.append(rpc(self.daemon.url, "sweep.start", LONG_SWEEP))
            except Exception as e:  # noqa: BLE001 - recorded and asserted below
                errors.append(repr(e))

        def read(i):
            barrier.wait()
            try:
                for _ in range(5):
                    reads.append(rpc(self.daemon.url, ("rig.status", "run.list", "sweep.status")[i % 3]))
            except Exception as e:  # noqa: BLE001
                errors.append(repr(e))

        threads = [threading.Thread(target=start) for _ in range(n)] + \
                  [threading.Thread(target=read, args=(i,)) for i in range(n)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=60)
        self.assertEqual(errors, [])
        won = [r for r in starts if "result" in r]
        busy = [r for r in starts if "error" in r]
        self.assertEqual(len(won), 1, starts)
        self.assertEqual(len(busy), n - 1, starts)
        for r in busy:
            self.assertEqual(r["error"]["code"], -32000, r)
        self.assertEqual(len(reads), 5 * n)
        self.assertTrue(all("result" in r for r in reads), [r for r in reads if "result" not in r][:3])
        self.assertEqual(rpc(self.daemon.url, "sweep.status")["result"]["run"]["id"], won[0]["result"]["run_id"])
        self.assertIn("result", rpc(self.daemon.url, "sweep.abort"))
        wait_for("the rig off and idle", lambda: rig_off(self.daemon.url))


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--daemon", required=True)
    p.add_argument("--cli", required=True)
    p.add_argument("--source-dir", required=True)
    ARGS, rest = p.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])
