#!/usr/bin/env python3
"""Priority-path benchmark: sweep.abort and rig.status latency while other clients flood the daemon
with 10 000-call batches. Loopback only, bounded by --trials.

Starts its own rheovaned on the emulated rig (--scene), with a tokens file of its own; --flooders
clients each POST a batch of --batch calls back to back; meanwhile, per trial, a sweep is started,
rig.status is called and timed, then sweep.abort is called and timed. Prints p50 / p99 / max of
both, and the batches the flooders got answered (so a flood that was refused is visible).

The flooders are processes of their own (--flooder-threads: threads of this process, as before
2026-12-17): a flooder thread parsing a 10 000-reply batch holds Python's GIL for tens of
milliseconds, and the timed call waited for it, a tail that was the bench's, not the daemon's.
Each timed call opens its connection first (timed apart, "connect"), then sends the request.
--stages runs the daemon at log level debug and prints, per method, where the daemon's time went
(its "rpc timing" lines: read, queue, handler, to_io, write).

  /usr/bin/python3 bench/rpc/priority_path.py --daemon build/ci/daemon/rheovaned --trials 60
  /usr/bin/python3 bench/rpc/priority_path.py --daemon build/ci/daemon/rheovaned --scene scenes/wire-faults.toml \
      --trials 100 --stages [--probe-nice -10]     # the issue's own condition
"""
import argparse
import http.client
import json
import multiprocessing
import os
import re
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


def timed_call(url, method, token):
    """One call on a fresh connection: (reply, connect ms, request-to-reply ms)."""
    host, port = url.split("//")[1].split(":")
    body = json.dumps({"jsonrpc": "2.0", "id": 1, "method": method, "params": {}})
    t0 = time.monotonic()
    conn = http.client.HTTPConnection(host, int(port), timeout=120)
    conn.connect()
    t1 = time.monotonic()
    conn.request("POST", "/rpc", body=body, headers={"Content-Type": "application/json", "Authorization": "Bearer " + token})
    reply = json.loads(conn.getresponse().read())
    t2 = time.monotonic()
    conn.close()
    return reply, (t1 - t0) * 1e3, (t2 - t1) * 1e3


def flood_forever(url, batch, token, answered, stop):
    """A flooder: POSTs the batch back to back until `stop`, reading (not parsing) each reply."""
    while not stop.is_set():
        try:
            req = urllib.request.Request(url + "/rpc", data=batch, method="POST",
                                         headers={"Content-Type": "application/json", "Authorization": "Bearer " + token})
            with urllib.request.urlopen(req, timeout=120) as r:
                r.read()
            with answered.get_lock():
                answered.value += 1
        except Exception:
            time.sleep(0.05)


STAGE_LINE = re.compile(r"rpc timing (\S+) lane=\S+ peer=\S+: read ([\d.]+) queue ([\d.]+) handler ([\d.]+) "
                        r"to_io ([\d.]+) write ([\d.]+) total ([\d.]+) ms")
STAGES = ("read", "queue", "handler", "to_io", "write", "total")


def print_stages(lines, methods):
    by_method = {}
    for line in lines:
        m = STAGE_LINE.search(line)
        if m and m.group(1) in methods:
            by_method.setdefault(m.group(1), []).append([float(v) for v in m.groups()[1:]])
    for method, rows in by_method.items():
        print(f"daemon stages of {method} (n={len(rows)}), ms p50 / p99 / max:")
        for i, stage in enumerate(STAGES):
            col = [r[i] for r in rows]
            print(f"  {stage:8s} {percentile(col, 0.5):8.3f} {percentile(col, 0.99):8.3f} {max(col):8.3f}")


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
    ap.add_argument("--flooder-threads", action="store_true",
                    help="flooders as threads of this process, parsing their replies (the bench before 2026-12-17)")
    ap.add_argument("--stages", action="store_true", help="print the daemon's own per-stage times (log level debug)")
    ap.add_argument("--probe-nice", type=int, default=None,
                    help="nice of the timed client (set after the daemon and flooders start): with -10, the "
                         "client's own wake-up behind the flooders (2 CPU-bound processes at nice 0) leaves "
                         "the figure, which then times the daemon as a client on another machine would see it")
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
                              os.path.join(tmp, "runs"), "--log-level", "debug" if a.stages else "warn", "--token-file",
                              os.path.join(tmp, "local-token")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        url = d.stdout.readline().split()[3]
        log_lines = []
        drain = threading.Thread(target=lambda: [log_lines.append(line) for line in d.stderr if "rpc timing" in line])
        drain.start()
        batch = json.dumps([{"jsonrpc": "2.0", "id": i, "method": a.method} for i in range(a.batch)]).encode()
        if a.flooder_threads:
            stop = threading.Event()
            answered = [0]

            def flood():
                while not stop.is_set():
                    try:
                        post(url, batch, token["bench-flood"])
                        answered[0] += 1
                    except Exception:
                        time.sleep(0.05)

            threads = [threading.Thread(target=flood) for _ in range(a.flooders)]
        else:
            stop = multiprocessing.Event()
            counter = multiprocessing.Value("i", 0)
            threads = [multiprocessing.Process(target=flood_forever, args=(url, batch, token["bench-flood"], counter, stop))
                       for _ in range(a.flooders)]
        for t in threads:
            t.start()
        if a.probe_nice is not None:
            os.setpriority(os.PRIO_PROCESS, 0, a.probe_nice)
        time.sleep(1.0)
        abort_ms, status_ms, connect_ms, aborted = [], [], [], 0
        abort_req_ms, status_req_ms = [], []
        plan = {"material": "steel", "amplitude_mm": 0.026, "start_hz": 60, "stop_hz": 600, "step_hz": 20,
                "dwell_s": 5, "settle_s": 0.5}
        t_start = time.monotonic()
        try:
            for _ in range(a.trials):
                call(url, "sweep.start", token["bench-op"], plan)
                time.sleep(0.05)
                _, connect, ms = timed_call(url, "rig.status", token["bench-op"])
                status_ms.append(connect + ms)
                status_req_ms.append(ms)
                connect_ms.append(connect)
                reply, connect, ms = timed_call(url, "sweep.abort", token["bench-op"])
                abort_ms.append(connect + ms)
                abort_req_ms.append(ms)
                connect_ms.append(connect)
                aborted += 1 if "result" in reply else 0
                while call(url, "sweep.status", token["bench-op"])["result"]["state"] == "running":
                    time.sleep(0.02)
        finally:
            stop.set()
            for t in threads:
                t.join(timeout=120)
            d.send_signal(signal.SIGTERM)
            d.wait(timeout=30)
            drain.join(timeout=10)
        wall = time.monotonic() - t_start
        answered_batches = answered[0] if a.flooder_threads else counter.value
        # The first two lines are the client's whole wait (connect + request to reply); then its parts.
        for name, values in (("sweep.abort", abort_ms), ("rig.status", status_ms), ("  connect", connect_ms),
                             ("  abort req", abort_req_ms), ("  status req", status_req_ms)):
            print(f"{name:12s} n={len(values)}  p50 {percentile(values, 0.5):7.1f} ms  p99 {percentile(values, 0.99):7.1f} ms"
                  f"  max {max(values):7.1f} ms  mean {statistics.mean(values):6.1f} ms")
        print(f"aborts that found a running sweep: {aborted}/{a.trials}; "
              f"{answered_batches} batches of {a.batch} {a.method} answered to {a.flooders} flooders in {wall:.1f} s")
        if a.stages:
            print_stages(log_lines, ("sweep.abort", "rig.status"))


if __name__ == "__main__":
    main()
