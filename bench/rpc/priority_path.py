#!/usr/bin/env python3
"""Priority-path benchmark: sweep.abort and rig.status latency while other clients flood the daemon
with 10 000-call batches. Loopback only, bounded by --trials.

Starts its own rheovaned on the emulated rig (--scene), with a tokens file of its own; --flooders
threads each POST a batch of --batch run.list calls back to back; meanwhile, per trial, a sweep is
started, rig.status is called and timed, then sweep.abort is called and timed. Prints p50 / p99 /
max of both, and the batches the flooders got answered (so a flood that was refused is visible).

  /usr/bin/python3 bench/rpc/priority_path.py --daemon build/ci/daemon/rheovaned --trials 100
"""
import argparse
import json
import os
import signal
import statistics
import subprocess
import tempfile
import threading
import time
import urllib.request


def post(url, payload, token, timeout=120):
    req = urllib.request.Request(url + "/rpc", data=payload, method="POST",
                                 headers={"Content-Type": "application/json", "Authorization": "Bearer " + token})
    with urllib.request.urlopen(req, timeout=timeout) as r:
        return json.loads(r.read())


def call(url, method, token, params=None):
    return post(url, json.dumps({"jsonrpc": "2.0", "id": 1, "method": method, "params": params or {}}).encode(), token)


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--daemon", required=True)
    ap.add_argument("--scene", default=os.path.join(os.path.dirname(__file__), "..", "..", "scenes", "surrogate-steel.toml"))
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--flooders", type=int, default=2)
    ap.add_argument("--batch", type=int, default=10000)
    ap.add_argument("--config-extra", default="",
                    help='TOML appended to the config, e.g. "[acquisition]\\nsched_fifo = false"')
    ap.add_argument("--method", default="sweep.status",
                    help="the flood's method (run.list costs one file open per stored run per call)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="rheovane-priority-") as tmp:
        tokens = os.path.join(tmp, "tokens")
        token = {}
        for name, role in (("bench-op", "operator"), ("bench-flood", "observer")):
            out = subprocess.run([a.daemon, "token", "add", name, "--role", role, "--tokens", tokens],
                                 capture_output=True, text=True, check=True).stdout
            token[name] = out.strip().splitlines()[-1]
        config = os.path.join(tmp, "rheovaned.toml")
        with open(config, "w") as f:
            f.write(f'[auth]\ntokens_file = "{tokens}"\n' + a.config_extra.replace("\\n", "\n") + "\n")
        d = subprocess.Popen([a.daemon, "--emulate", a.scene, "--config", config, "--port", "0", "--runs-dir",
                              os.path.join(tmp, "runs"), "--log-level", "warn", "--token-file",
                              os.path.join(tmp, "local-token")], stdout=subprocess.PIPE, text=True)
        url = d.stdout.readline().split()[3]
        stop = threading.Event()
        answered = [0]
        batch = json.dumps([{"jsonrpc": "2.0", "id": i, "method": a.method} for i in range(a.batch)]).encode()

        def flood():
            while not stop.is_set():
                try:
                    post(url, batch, token["bench-flood"])
                    answered[0] += 1
                except Exception:
                    time.sleep(0.05)

        threads = [threading.Thread(target=flood) for _ in range(a.flooders)]
        for t in threads:
            t.start()
        time.sleep(1.0)
        abort_ms, status_ms, aborted = [], [], 0
        plan = {"material": "steel", "amplitude_mm": 0.026, "start_hz": 60, "stop_hz": 600, "step_hz": 20,
                "dwell_s": 5, "settle_s": 0.5}
        t_start = time.monotonic()
        try:
            for _ in range(a.trials):
                call(url, "sweep.start", token["bench-op"], plan)
                time.sleep(0.05)
                t0 = time.monotonic()
                call(url, "rig.status", token["bench-op"])
                status_ms.append((time.monotonic() - t0) * 1e3)
                t0 = time.monotonic()
                reply = call(url, "sweep.abort", token["bench-op"])
                abort_ms.append((time.monotonic() - t0) * 1e3)
                aborted += 1 if "result" in reply else 0
                while call(url, "sweep.status", token["bench-op"])["result"]["state"] == "running":
                    time.sleep(0.02)
        finally:
            stop.set()
            for t in threads:
                t.join(timeout=120)
            d.send_signal(signal.SIGTERM)
            d.wait(timeout=30)
        wall = time.monotonic() - t_start
        for name, values in (("sweep.abort", abort_ms), ("rig.status", status_ms)):
            print(f"{name:12s} n={len(values)}  p50 {percentile(values, 0.5):7.1f} ms  p99 {percentile(values, 0.99):7.1f} ms"
                  f"  max {max(values):7.1f} ms  mean {statistics.mean(values):6.1f} ms")
        print(f"aborts that found a running sweep: {aborted}/{a.trials}; "
              f"{answered[0]} batches of {a.batch} {a.method} answered to {a.flooders} flooders in {wall:.1f} s")


if __name__ == "__main__":
    main()
