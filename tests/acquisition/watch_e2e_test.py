#!/usr/bin/env python3
"""End-to-end: rheovaned on the emulated rig, a sweep started with the CLI, and `rheovane watch`
showing it live. Checks that live.* notifications arrive with consecutive sequence numbers
(decimation reported, never hidden), that rolling omega and spectra come per point, that every
point's live.point frame carries the omega the run file stores, and that the acquisition
counters report no drop. Loopback only; every wait is bounded.
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import urllib.request

import h5py

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import auth_headers, local_token  # noqa: E402


def rpc(url, method, params=None):
    body = json.dumps({"jsonrpc": "2.0", "id": 1, "method": method, "params": params or {}}).encode()
    req = urllib.request.Request(url + "/rpc", data=body, headers={"Content-Type": "application/json",
                                                            "Authorization": "Bearer " + local_token(url)})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--daemon", required=True)
    ap.add_argument("--cli", required=True)
    ap.add_argument("--source-dir", required=True)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as runs:
        d = subprocess.Popen([a.daemon, "--emulate", a.source_dir + "/scenes/surrogate-steel.toml", "--port", "0",
                              "--runs-dir", runs, "--log-level", "warn"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            line = d.stdout.readline()
            assert "listening on" in line, line + d.stderr.read()
            url = line.split()[3]
            watch = subprocess.Popen([a.cli, "--url", url, "--json", "watch", "--rate", "50", "--until-finished",
                                      "--duration", "60"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            # The watcher prints nothing until subscribed in --json mode; give it a moment by
            # asking the daemon until it lists the subscription.
            for _ in range(100):
                subs = rpc(url, "live.status")["result"]["subscriptions"]
                if subs:
                    break
                subprocess.run(["sleep", "0.05"], check=True)
            assert subs, "rheovane watch never subscribed"
            sweep = subprocess.run([a.cli, "--url", url, "--json", "sweep", "--material", "steel", "--amplitude-mm",
                                    "0.026", "--freq", "60:260:50", "--dwell", "2"],
                                   capture_output=True, text=True, timeout=120)
            assert sweep.returncode == 0, sweep.stderr
            out, err = watch.communicate(timeout=70)
            assert watch.returncode == 0, err
            notes = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
            live = [n for n in notes if n["method"].startswith("live.")]
            seqs = [n["params"]["seq"] for n in live]
            assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), "sequence numbers must be consecutive"
            methods = {n["method"] for n in live}
            assert {"live.omega", "live.spectrum", "live.point", "live.sweep"} <= methods, methods
            points = [n["params"]["point"] for n in live if n["method"] == "live.point"]
            assert len(points) == 5, len(points)
            assert all(p["regime"] in ("frictional", "fluidized", "recovered") for p in points), points
            # The emulated sweep runs far faster than real time: at 50 Hz most omega frames are
            # decimated, and the frames that are sent say how many they stand for.
            assert sum(n["params"]["decimated"] for n in live if n["method"] == "live.omega") > 0
            status = rpc(url, "live.status")["result"]["acquisition"]
            for s in ("theta", "dz"):
                assert status[s]["lost"] == 0, status
                assert status[s]["out_of_order"] == 0 and status[s]["late"] == 0, status
            files = [f for f in __import__("os").listdir(runs) if f.endswith(".h5")]
            assert len(files) == 1, files
            with h5py.File(runs + "/" + files[0], "r") as h:
                for p in points:
                    g = h["entry/points/point_%03d" % p["index"]]
                    stored = g.attrs["omega_rad_s"]
                    assert abs(stored - p["omega_rad_s"]) <= 1e-12 * max(1.0, abs(stored)), (stored, p)
                    assert len(g["theta/time"]) == p["theta_samples"]
            print("ok: %d live notifications, %d points, run %s" % (len(live), len(points), files[0]))
        finally:
            d.send_signal(signal.SIGTERM)
            try:
                d.wait(timeout=10)
            except subprocess.TimeoutExpired:
                d.kill()
    return 0


if __name__ == "__main__":
    sys.exit(main())
