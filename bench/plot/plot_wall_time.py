#!/usr/bin/env python3
"""Wall time of `rheovane plot` on a 100-point run: each figure kind (sweep, spectrum, theta, dz)
and each format (png, svg, pdf), the median of --repeats runs, and the overlay of three runs.
Makes its own run on the emulated steel rig (pace 0) first; loopback only.

  /usr/bin/python3 bench/plot/plot_wall_time.py --daemon build/ci/daemon/rheovaned --cli build/ci/cli/rheovane
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tests"))
sys.path.insert(0, os.path.join(HERE, "..", "..", "clients", "python"))
from rheovane_testlib import EmulatedDaemon  # noqa: E402
import rheovane_client  # noqa: E402


def median_wall(cmd, repeats):
    walls = []
    for _ in range(repeats):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        walls.append(time.perf_counter() - t)
    return statistics.median(walls), min(walls)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--daemon", required=True)
    ap.add_argument("--cli", required=True)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    scene = os.path.join(HERE, "..", "..", "scenes", "surrogate-steel.toml")
    with tempfile.TemporaryDirectory(prefix="rheovane-plotbench-") as tmp:
        daemon = EmulatedDaemon(a.daemon, scene, os.path.join(tmp, "runs"))
        try:
            client = rheovane_client.Client(daemon.url)
            runs = [client.sweep(amplitude_mm=amp, start_hz=30, stop_hz=723, step_hz=7, dwell_s=0.3, settle_s=0.1)
                    for amp in (0.026, 0.02, 0.032)]
        finally:
            daemon.stop()
        run = runs[0]["file"]
        print(f"run of {len(runs[0]['points'])} points, {os.path.getsize(run) / 1e6:.1f} MB; median (min) of {a.repeats}")
        print("| figure | png | svg | pdf |\n|---|---|---|---|")
        for what in ("sweep", "spectrum", "theta", "dz"):
            cells = []
            for fmt in ("png", "svg", "pdf"):
                extra = ["--point", "50"] if what != "sweep" else []
                cmd = [a.cli, "plot", run, "--what", what, *extra, "-o", os.path.join(tmp, f"{what}.{fmt}")]
                med, best = median_wall(cmd, a.repeats)
                cells.append(f"{med * 1e3:.0f} ({best * 1e3:.0f}) ms")
            print(f"| {what} | " + " | ".join(cells) + " |")
        cmd = [a.cli, "plot", *[r["file"] for r in runs], "-o", os.path.join(tmp, "overlay.png")]
        med, best = median_wall(cmd, a.repeats)
        print(f"| three runs overlaid | {med * 1e3:.0f} ({best * 1e3:.0f}) ms | | |")


if __name__ == "__main__":
    main()
