#!/usr/bin/python3
"""The emulated rig against the seed's experiment (issue 13 item 5), from campaign folders.

For each set of points that differ only in f/f1 (same material, amplitude and other grid keys) it
prints omega/omega_max against f/f1, omega_max against the seed's b A (b = 4.66 rad/s/mm, steel),
and the measured f1 three ways, against sqrt(g/A)/2pi: the interval of the steepest rise (the
largest slope d omega / d(f/f1) between adjacent points), and where omega first reaches omega_max / 4 and
omega_max / 2, linearly interpolated between the bracketing points. Also the wall s per point.

    /usr/bin/python3 bench/dem/rig_results.py DIR [DIR ...]    # DIR: a campaign's --out folder
"""
import csv
import math
import os
import sys
from collections import defaultdict

B_SEED = 4.66e3  # rad/s per m (4.66 rad/s/mm)
META = {"index", "id", "seed", "frequency", "f1", "f_over_f1", "drive.f_over_f1", "observable", "value",
        "stderr", "stderr_converged", "transient", "transient_found", "t_driven", "t_averaged",
        "time_unit", "wall_s", "injected_rate", "dissipated_bottom_rate", "dissipated_bulk_rate",
        "bottom_share", "coordination", "erot_over_etra", "stop", "detail"}


def sets_of(path):
    rows = list(csv.DictReader(open(os.path.join(path, "points.csv"))))
    groups = defaultdict(list)
    for r in rows:
        key = tuple((k, r[k]) for k in r if k not in META)
        groups[key].append(r)
    return groups


def crossing(points, level):
    """First f/f1 where omega reaches `level` on the rise, interpolated; None if never."""
    for (x0, w0), (x1, w1) in zip(points, points[1:]):
        if w0 < level <= w1:
            return x0 + (level - w0) * (x1 - x0) / (w1 - w0)
    return None


def report(key, rows):
    rows = sorted(rows, key=lambda r: float(r["f_over_f1"]))
    amp = float(rows[0]["amplitude"])
    pts = [(float(r["f_over_f1"]), float(r["value"])) for r in rows]
    w_max = max(w for _, w in pts)
    f1_theory = float(rows[0]["f1"])
    half = crossing(pts, 0.5 * w_max)
    quarter = crossing(pts, 0.25 * w_max)
    jumps = [((w1 - w0) / (x1 - x0), x0, x1) for (x0, w0), (x1, w1) in zip(pts, pts[1:])]
    steepest = max(jumps) if jumps else None
    label = ", ".join(f"{k}={v}" for k, v in key if k != "amplitude") or "-"
    print(f"\n{label}, A = {amp * 1e3:.3g} mm: f1 theory {f1_theory:.1f} Hz")
    print("| f/f1 | omega (rad/s) | omega/omega_max | wall s |\n|---|---|---|---|")
    for r in rows:
        w, se = float(r["value"]), float(r["stderr"])
        print(f"| {float(r['f_over_f1']):.2f} | {w:.3f} ± {se:.3f} | {w / w_max:.2f} | {float(r['wall_s']):.1f} |")
    walls = [float(r["wall_s"]) for r in rows]
    print(f"omega_max = {w_max:.3f} rad/s against b A = {B_SEED * amp:.3f} ({w_max / (B_SEED * amp) - 1:+.0%})")
    if steepest is not None:
        print(f"steepest rise: {steepest[1]:.2f} -> {steepest[2]:.2f} f1 ({steepest[0]:.2f} rad/s per f1)")
    for name, x in (("omega_max/4", quarter), ("omega_max/2", half)):
        if x is not None:
            print(f"f1 (omega = {name}) = {x:.2f} f1 theory = {x * f1_theory:.1f} Hz ({x - 1:+.0%})")
        else:
            print(f"f1: omega never crosses {name} on a rise in this grid")
    print(f"wall s per point: mean {sum(walls) / len(walls):.1f}, max {max(walls):.1f}")


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    for path in sys.argv[1:]:
        print(f"## {path}")
        for key, rows in sorted(sets_of(path).items()):
            report(key, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
