#!/usr/bin/env python3
"""The plan queue through the real daemon and CLI (issue 12 items 1, 2 and 5): plans run one at a
time in order while the queue is edited, a plan that fails its checks is refused at queue.add
with sweep.start's message, an operator step waits for queue.continue, the queue and its history
survive a restart (and stay stopped) and a kill -9 (the plan it ran comes back interrupted, the
rest pending), and the amplitude series recovers omega_max = b A and f1 = sqrt(g/A)/2pi within
its errors on the surrogate. Short sweeps on a scene paced to real time where a plan must be
caught running, at pace 0 for the series. Talks to 127.0.0.1 only.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import unittest
import urllib.request

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import EmulatedDaemon, auth_headers, wait_for  # noqa: E402

ARGS = None
SHORT = {"frequencies_hz": [100, 130, 160], "dwell_s": 0.4, "settle_s": 0.2}  # ~2 s paced


def rpc(daemon, method, params=None):
    body = {"jsonrpc": "2.0", "id": 1, "method": method}
    if params is not None:
        body["params"] = params
    req = urllib.request.Request(daemon.url + "/rpc", json.dumps(body).encode(), auth_headers(daemon.url))
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def ok(daemon, method, params=None):
    reply = rpc(daemon, method, params)
    if "error" in reply:
        raise AssertionError(f"{method} refused: {reply['error']}")
    return reply["result"]



class Notifications:
    """Every notification the daemon pushes on one WebSocket session, collected on a thread."""

    def __init__(self, daemon):
        import websocket  # python3-websocket
        self.messages, self.lock = [], threading.Lock()
        header = ["Authorization: " + auth_headers(daemon.url)["Authorization"]]
        self.ws = websocket.create_connection(daemon.url.replace("http://", "ws://") + "/ws", header=header, timeout=30,
                                              suppress_origin=True)
        self.thread = threading.Thread(target=self.read, daemon=True)
        self.thread.start()

    def read(self):
        try:
            while True:
                m = json.loads(self.ws.recv())
                with self.lock:
                    self.messages.append(m)
        except Exception:  # closed: the test is over
            return

    def events(self, method):
        with self.lock:
            return [m["params"] for m in self.messages if m.get("method") == method]

    def close(self):
        self.ws.close()


def sweep_plan(amplitude_mm=0.026, **extra):
    return {"kind": "sweep", "params": dict(SHORT, amplitude_mm=amplitude_mm, **extra)}


class Queue(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="rheovane-queue-")
        cls.runs = os.path.join(cls.tmp.name, "runs")
        with open(os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")) as f:
            text = f.read()
        cls.paced = os.path.join(cls.tmp.name, "surrogate-steel-paced.toml")
        with open(cls.paced, "w") as f:
            f.write(text.replace("pace = 0.0", "pace = 1.0"))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def start(self, scene=None, runs=None):
        return EmulatedDaemon(ARGS.daemon, scene or self.paced, runs or self.runs)

    def cli(self, daemon, *args):
        return subprocess.run([ARGS.cli, "--url", daemon.url, *args], capture_output=True, text=True, timeout=60)

    def current(self, daemon):
        return ok(daemon, "queue.list")["current"]

    def test_1_plans_run_in_order_while_the_queue_is_edited(self):
        d = self.start()
        try:
            added = []
            for i in range(4):  # the first long enough (~4 s) to be edited around while it runs
                freq = "100,120,140,160,180,200" if i == 0 else "100,130,160"
                r = self.cli(d, "queue", "add", "--amplitude-mm", "0.026", "--freq", freq, "--dwell", "0.4", "--settle", "0.2")
                self.assertEqual(r.returncode, 0, r.stderr)
                added.append(r.stdout.strip())
            self.assertEqual(added, ["q-1", "q-2", "q-3", "q-4"])
            listing = self.cli(d, "queue")
            self.assertIn("4 pending; about 9 s of rig time", listing.stdout, listing.stdout)
            self.assertEqual(self.cli(d, "queue", "start").returncode, 0)
            first = wait_for("q-1 running", lambda: (self.current(d) or {}).get("run_ids") and self.current(d))
            self.assertEqual(first["id"], "q-1")
            # Edits while q-1 runs: q-4 next, q-3 out; the running one cannot be removed.
            self.assertEqual(self.cli(d, "queue", "mv", "q-4", "0").returncode, 0)
            self.assertEqual(self.cli(d, "queue", "rm", "q-3").returncode, 0)
            refused = rpc(d, "queue.remove", {"id": "q-1"})
            self.assertEqual(refused["error"]["code"], -32000, refused)
            self.assertIn("queue.stop", refused["error"]["message"])
            self.assertEqual([i["id"] for i in ok(d, "queue.list")["pending"]], ["q-4", "q-2"])
            done = wait_for("the queue to finish", lambda: (lambda q: q["state"] == "stopped" and q)(ok(d, "queue.list")),
                            timeout_s=60)
            history = done["history"]
            self.assertEqual([i["id"] for i in history], ["q-1", "q-4", "q-2"])
            self.assertEqual({i["state"] for i in history}, {"complete"})
            self.assertEqual(done["pending"], [])
            starts = [i["started_at"] for i in history]
            self.assertEqual(starts, sorted(starts))
            for item in history:
                self.assertEqual(len(item["run_ids"]), 1)
                run = ok(d, "run.get", {"id": item["run_ids"][0]})
                self.assertEqual(run["state"], "complete")
                self.assertEqual(run["started_by"], item["added_by"])
            self.assertIn("queue.add", json.dumps(ok(d, "audit.list", {"limit": 50})))
        finally:
            self.assertEqual(d.stop(), 0)

    def test_2_a_plan_that_fails_its_checks_is_refused_at_add(self):
        d = self.start()
        try:
            bad = dict(SHORT, amplitude_mm=5.0)
            by_sweep = rpc(d, "sweep.start", bad)["error"]
            by_queue = rpc(d, "queue.add", {"plan": {"kind": "sweep", "params": bad}})["error"]
            self.assertEqual(by_queue["code"], -32602)
            self.assertEqual(by_queue["message"], by_sweep["message"])
            typo = rpc(d, "queue.add", {"plan": {"kind": "sweep", "params": dict(SHORT, amplitude_mm=0.026, dwel_s=1)}})
            self.assertIn("did you mean 'dwell_s'", typo["error"]["message"])
            r = self.cli(d, "queue", "add", "--amplitude-mm", "5", "--freq", "100,130")
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("amplitude_mm", r.stderr)
        finally:
            self.assertEqual(d.stop(), 0)

    def test_3_an_operator_step_waits_for_continue(self):
        d = self.start()
        notes = Notifications(d)
        try:
            op = ok(d, "queue.add", {"plan": {"kind": "operator", "message": "load glass beads, then continue"}})["id"]
            after = ok(d, "queue.add", {"plan": sweep_plan()})["id"]
            ok(d, "queue.start")
            wait_for("the operator step", lambda: (self.current(d) or {}).get("state") == "waiting")
            time.sleep(1.0)  # it must still wait, and nothing else may have started
            q = ok(d, "queue.list")
            self.assertEqual(q["current"]["id"], op)
            self.assertEqual(q["current"]["state"], "waiting")
            self.assertEqual(ok(d, "sweep.status")["state"], "idle")
            r = self.cli(d, "queue", "continue")
            self.assertEqual(r.returncode, 0, r.stderr)
            wait_for(after + " complete", lambda: ok(d, "queue.get", {"id": after})["state"] == "complete", timeout_s=30)
            self.assertEqual(ok(d, "queue.get", {"id": op})["state"], "complete")
            # Every change was announced, in order, to a client that only listens.
            events = [(n["event"], n["id"]) for n in wait_for("the last notification", lambda: (
                lambda e: any(n["event"] == "item_finished" and n["id"] == after for n in e) and e)(
                notes.events("queue.changed")))]
            expected = [("added", op), ("added", after), ("started", ""), ("item_started", op), ("item_finished", op),
                        ("item_started", after), ("run_started", after), ("item_finished", after)]
            self.assertEqual([e for e in events if e in expected], expected, events)
        finally:
            notes.close()
            self.assertEqual(d.stop(), 0)

    def test_4_restart_keeps_the_queue_and_does_not_start_it(self):
        d = self.start()
        try:
            before = ok(d, "queue.list", {"history": 1000})
            a = ok(d, "queue.add", {"plan": sweep_plan()})["id"]
            b = ok(d, "queue.add", {"plan": {"kind": "operator", "message": "swap the vane"}})["id"]
        finally:
            self.assertEqual(d.stop(), 0)
        d = self.start()
        try:
            q = ok(d, "queue.list", {"history": 1000})
            self.assertEqual([i["id"] for i in q["pending"]], [a, b])
            self.assertEqual(len(q["history"]), len(before["history"]))
            time.sleep(1.0)
            q = ok(d, "queue.list")
            self.assertEqual(q["state"], "stopped")
            self.assertIsNone(q["current"])
            self.assertEqual(ok(d, "sweep.status")["state"], "idle")
            ok(d, "queue.clear")
        finally:
            self.assertEqual(d.stop(), 0)

    def test_5_kill9_during_a_plan_marks_it_interrupted_and_keeps_the_rest(self):
        d = self.start()
        killed = None
        try:
            long = ok(d, "queue.add", {"plan": sweep_plan(frequencies_hz=[100, 120, 140, 160, 180, 200], dwell_s=1.0)})["id"]
            rest = ok(d, "queue.add", {"plan": sweep_plan()})["id"]
            ok(d, "queue.start")
            item = wait_for("a point of " + long, lambda: (lambda c: c and c["run_ids"] and c)(self.current(d)))
            wait_for("a point stored", lambda: ok(d, "sweep.status").get("progress", {}).get("done", 0) >= 1)
            killed = item["run_ids"][0]
            d.proc.kill()
            d.proc.wait(timeout=10)
        finally:
            if d.proc.poll() is None:
                d.stop()
        d = self.start()
        try:
            q = ok(d, "queue.list", {"history": 1000})
            self.assertEqual(q["state"], "stopped")
            self.assertEqual([i["id"] for i in q["pending"]], [rest])
            was = ok(d, "queue.get", {"id": long})
            self.assertEqual(was["state"], "interrupted", was)
            self.assertEqual(was["run_ids"], [killed])
            run = ok(d, "run.get", {"id": killed})
            self.assertEqual(run["state"], "interrupted")
            ok(d, "queue.clear")
        finally:
            self.assertEqual(d.stop(), 0)

    def test_5b_stop_now_aborts_the_running_plan_and_leaves_the_rig_safe(self):
        d = self.start()
        try:
            long = ok(d, "queue.add", {"plan": sweep_plan(frequencies_hz=[100, 120, 140, 160, 180, 200], dwell_s=1.0)})["id"]
            rest = ok(d, "queue.add", {"plan": sweep_plan()})["id"]
            ok(d, "queue.start")
            wait_for("a point of " + long, lambda: ok(d, "sweep.status").get("progress", {}).get("done", 0) >= 1)
            r = self.cli(d, "queue", "stop", "--now")
            self.assertEqual(r.returncode, 0, r.stderr)
            was = wait_for(long + " to end", lambda: (lambda i: i["state"] not in ("running", "pending") and i)(
                ok(d, "queue.get", {"id": long})))
            self.assertEqual(was["state"], "aborted", was)
            self.assertEqual(ok(d, "run.get", {"id": was["run_ids"][0]})["state"], "aborted")
            q = ok(d, "queue.list")
            self.assertEqual(q["state"], "stopped")
            self.assertEqual([i["id"] for i in q["pending"]], [rest])
            rig = ok(d, "rig.status")
            self.assertFalse(rig["shaker"].get("output_on", False))
            self.assertFalse(rig["motor"].get("output_on", False))
            ok(d, "queue.clear")
        finally:
            self.assertEqual(d.stop(), 0)

    def test_6_the_amplitude_series_recovers_b_and_the_square_root_law(self):
        scene = os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")
        d = self.start(scene=scene, runs=os.path.join(self.tmp.name, "series"))
        try:
            t0 = time.monotonic()
            params = {"start_hz": 40, "stop_hz": 400, "step_hz": 10, "dwell_s": 1.0, "settle_s": 0.5}
            r = self.cli(d, "queue", "add", "--amplitudes-mm", "0.02,0.026,0.035", "--freq", "40:400:10", "--dwell", "1",
                         "--settle", "0.5")
            self.assertEqual(r.returncode, 0, r.stderr)
            item = r.stdout.strip()
            self.assertEqual(ok(d, "queue.get", {"id": item})["plan"]["params"]["start_hz"], params["start_hz"])
            ok(d, "queue.start")
            done = wait_for("the series", lambda: (lambda i: i["state"] not in ("pending", "running") and i)(
                ok(d, "queue.get", {"id": item})), timeout_s=60)
            print(f"amplitude series: {time.monotonic() - t0:.1f} s at pace 0")
            self.assertEqual(done["state"], "complete", done["message"])
            res = done["result"]
            b, k, p = res["omega_max_vs_amplitude"], res["f1_vs_theory"], res["f1_power_law"]
            print(f"b = {b['slope']:.3f} +- {b['slope_err_scaled']:.3f} rad/s/mm (scene 4.66); "
                  f"f1 / (sqrt(g/A)/2pi) = {k['slope']:.3f} +- {k['slope_err_scaled']:.3f}; "
                  f"f1 ~ A^{p['slope']:.3f} +- {p['slope_err_scaled']:.3f}")
            self.assertLess(abs(b["slope"] - 4.66), 3 * b["slope_err_scaled"])
            self.assertLess(abs(k["slope"] - 1.0), 3 * k["slope_err_scaled"])
            self.assertLess(abs(p["slope"] + 0.5), 3 * p["slope_err_scaled"])
            self.assertEqual(len(done["run_ids"]), 3)
            self.check_result_file(done)
        finally:
            self.assertEqual(d.stop(), 0)

    def test_7_repeats_give_the_average_normalised_curve_and_its_spread(self):
        scene = os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")
        d = self.start(scene=scene, runs=os.path.join(self.tmp.name, "repeats"))
        try:
            r = self.cli(d, "queue", "add", "--count", "4", "--amplitude-mm", "0.026", "--freq", "60:400:20", "--dwell", "1",
                         "--settle", "0.5")
            self.assertEqual(r.returncode, 0, r.stderr)
            item = r.stdout.strip()
            self.assertEqual(ok(d, "queue.get", {"id": item})["kind"], "repeats")
            ok(d, "queue.start")
            done = wait_for("the repeats", lambda: (lambda i: i["state"] not in ("pending", "running") and i)(
                ok(d, "queue.get", {"id": item})), timeout_s=60)
            self.assertEqual(done["state"], "complete", done["message"])
            res = done["result"]
            self.assertEqual(res["realizations"], 4)
            self.assertEqual(len(done["run_ids"]), 4)
            top = max(res["curve"], key=lambda row: row["omega_over_omega_max"] or 0)
            self.assertGreater(top["omega_over_omega_max"], 0.9)
            self.assertIsNotNone(top["omega_over_omega_max_std"])
            spread = res["relative_spread_flowing"]
            print(f"repeats: f1 = {res['f1_hz']['mean']:.1f} +- {res['f1_hz']['std']:.1f} Hz, spread where it flows "
                  f"{100 * spread:.1f} %")
            self.assertTrue(0.0 < spread < 0.2, spread)  # the surrogate's 8 % fluctuations, averaged over the dwell
            import h5py
            with h5py.File(done["result_file"], "r") as f:
                self.assertEqual(len(f["entry/data/omega_over_omega_max"]), len(res["curve"]))
        finally:
            self.assertEqual(d.stop(), 0)

    def check_result_file(self, item):
        import h5py
        with h5py.File(item["result_file"], "r") as f:
            entry = f["entry"]
            self.assertEqual(entry.attrs["queue_item"], item["id"])
            self.assertEqual(list(entry["data/amplitude"][()]), [0.02, 0.026, 0.035])
            for run in item["run_ids"]:  # the external links reach each run's own entry
                self.assertEqual(entry["runs"][run].attrs["run_id"], run)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--daemon", required=True)
    parser.add_argument("--cli", required=True)
    parser.add_argument("--source-dir", required=True)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
