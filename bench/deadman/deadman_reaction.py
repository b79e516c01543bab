#!/usr/bin/env python3
"""Dead-man reaction time: kill -9 of rheovaned mid-sweep -> both outputs read off by a separate
SCPI client, over N trials on the hardware path (rheovane-rig's virtual instruments in their own
process, rheovaned with a [rig] config). Prints each trial and p50/p99 (docs/performance/deadman.md).

    python3 bench/deadman/deadman_reaction.py BUILD_DIR [TRIALS]
"""
import os
import statistics
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(SOURCE, "tests", "reliability"))
import rigtools  # noqa: E402

SWEEP = {"material": "glass", "amplitude_mm": 0.05, "frequencies_hz": [60, 80, 100, 120], "settle_s": 0.3,
         "dwell_s": 5.0}


def percentile(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q * (len(s) - 1))))]


def trial(build, rig, tmp, k):
    runs = os.path.join(tmp, f"runs-{k}")
    config = os.path.join(tmp, f"lab-{k}.toml")
    with open(config, "w") as f:
        f.write(rig.config(runs, guard=os.path.join(build, "guard", "rheovane-guard")))
    d = rigtools.Daemon(os.path.join(build, "daemon", "rheovaned"), ["--config", config, "--log-level", "warn"])
    d.call("sweep.start", SWEEP)
    fg, psu = rigtools.Scpi(rig.endpoints["shaker"]), rigtools.Scpi(rig.endpoints["supply"])
    rigtools.wait_for("outputs on", lambda: fg.query(":OUTP1?") == "1" and psu.query(":OUTP? CH1") == "ON", 20)
    killed = d.kill9()
    off = {}
    while len(off) < 2 and time.monotonic() - killed < 30:
        if "fg" not in off and fg.query(":OUTP1?") == "0":
            off["fg"] = time.monotonic()
        if "psu" not in off and psu.query(":OUTP? CH1") == "OFF":
            off["psu"] = time.monotonic()
        time.sleep(0.002)
    fg.close()
    psu.close()
    guard = rigtools.wait_for("guard line", lambda: rigtools.guard_lines(runs), 30)[-1]
    return max(off.values()) - killed, guard["reaction_s"]


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    build = os.path.abspath(sys.argv[1])
    trials = int(sys.argv[2]) if len(sys.argv) > 2 else 20
    rig = rigtools.Rig(os.path.join(build, "sim-backend", "instruments", "rheovane-rig"),
                       os.path.join(SOURCE, "scenes", "wire-glass.toml"))
    seen, inner = [], []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for k in range(trials):
                both_off, guard_s = trial(build, rig, tmp, k)
                seen.append(both_off)
                inner.append(guard_s)
                print(f"trial {k:2d}: kill -9 -> both outputs read off {1e3 * both_off:7.1f} ms "
                      f"(guard: EOF -> confirmed {1e3 * guard_s:6.1f} ms)")
    finally:
        rig.stop()
    print(f"{trials} trials: kill -9 -> outputs off p50 {1e3 * percentile(seen, 0.5):.1f} ms, "
          f"p99 {1e3 * percentile(seen, 0.99):.1f} ms, max {1e3 * max(seen):.1f} ms; "
          f"guard's own EOF -> confirmed p50 {1e3 * statistics.median(inner):.1f} ms")
    return 0 if max(seen) < 2.0 else 1


if __name__ == "__main__":
    sys.exit(main())
