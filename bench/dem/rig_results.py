#!/usr/bin/python3
"""The emulated rig against the seed's experiment (issue 13 item 5), from campaign folders.

For each set of points that differ only in f/f1 (same material, amplitude and other grid keys) it
prints omega/omega_max against f/f1, omega_max against the seed's b A (b = 4.66 rad/s/mm, steel),
and the measured f1 three ways, against sqrt(g/A)/2pi: the interval of the steepest rise (the
largest slope d omega / d(f/f1) between adjacent points), and where omega first reaches omega_max / 4 and
omega_max / 2, linearly interpolated between the bracketing points. Also the wall s per point.

    /usr/bin/python3 bench/dem/rig_results.py DIR [DIR ...]    # DIR: a campaign's --out folder

With --after T the tables use each point's omega from T s driven on (from campaign.h5) instead of
the campaign's own (after its detected transient): the long-dwell tables of docs/PHYSICS.md,
`--merge --windows 4 --after 4` over the 30 s campaigns' folders. Points are grouped by their
physical amplitude, so folders that set it in [set] and folders that grid it merge.
"""
import argparse
import csv
import math
import os
import statistics
import sys
from collections import defaultdict

B_SEED = 4.66e3  # rad/s per m (4.66 rad/s/mm)
VANE_R = 0.0175  # m, half the vane's length
T0_S = math.sqrt(10 * 4e-3 / 9.81)  # the rig's time unit (campaign.h5's series are in t0)
META = {"index", "id", "seed", "frequency", "f1", "f_over_f1", "drive.f_over_f1", "observable", "value",
        "stderr", "stderr_converged", "transient", "transient_found", "t_driven", "t_averaged",
        "time_unit", "wall_s", "injected_rate", "dissipated_bottom_rate", "dissipated_bulk_rate",
        "bottom_share", "coordination", "erot_over_etra", "stop", "detail", "scene.seed",
        "drive.amplitude_m"}  # the grid's spelling of the amplitude column


def sets_of(paths, after=None):
    """Points grouped by everything but f/f1 and the seed; with `after`, each point's value is its
    omega from `after` s on."""
    groups = defaultdict(list)
    for path in paths:
        late = late_omegas(path, after) if after is not None else {}
        for r in csv.DictReader(open(os.path.join(path, "points.csv"))):
            key = tuple((k, r[k]) for k in r if k not in META and r[k] != "")
            if after is not None:
                r = dict(r, value=repr(late[r["id"]]), stderr="nan")
            groups[key].append(r)
    return groups


def driven_series(g):
    """(time in s, vane angle) of one point's group in campaign.h5."""
    return g["data/time"][:] * T0_S, g["data/vane_theta"][:]


def omega_after(t, theta, after):
    i0 = next(i for i, ti in enumerate(t) if ti >= t[0] + after - 1e-6)
    return (theta[-1] - theta[i0]) / (t[-1] - t[i0])


def late_omegas(path, after):
    """Point id -> its omega from `after` s driven on."""
    import h5py  # only here: the tables need no HDF5
    with h5py.File(os.path.join(path, "campaign.h5"), "r") as f:
        return {f[k].attrs["id"].decode(): omega_after(*driven_series(f[k]), after)
                for k in f if k.startswith("point_")}


def seed_means(rows):
    """(f/f1, mean omega, its standard error, wall s, seeds) per f/f1, averaged over the seeds."""
    by_x = defaultdict(list)
    for r in rows:
        by_x[round(float(r["f_over_f1"]), 6)].append(r)
    out = []
    for x, rs in sorted(by_x.items()):
        ws = [float(r["value"]) for r in rs]
        se = statistics.stdev(ws) / math.sqrt(len(ws)) if len(ws) > 1 else float(rs[0]["stderr"])
        out.append((x, statistics.fmean(ws), se, statistics.fmean(float(r["wall_s"]) for r in rs), len(ws)))
    return out


def windows(path, step, after):
    """omega over each `step` s of every point's driven series, from the campaign's campaign.h5,
    and over the whole series from `after` s on (None: not printed), with the standard error of
    the mean of its `step` s windows."""
    import h5py  # only here: the tables need no HDF5
    with h5py.File(os.path.join(path, "campaign.h5"), "r") as f:
        for name in sorted(k for k in f if k.startswith("point_")):
            g = f[name]
            t, theta = driven_series(g)
            rates = []
            for k in range(int(round((t[-1] - t[0]) / step))):
                lo, hi = t[0] + k * step - 1e-6, t[0] + (k + 1) * step + 1e-6
                sel = [i for i, ti in enumerate(t) if lo <= ti <= hi]
                rates.append((theta[sel[-1]] - theta[sel[0]]) / (t[sel[-1]] - t[sel[0]]))
            # the instantaneous speed after the first 0.25 s: how hard the vane stick-slips
            spin = sorted(abs(w) / T0_S for w, ti in zip(g["data/vane_omega"][:], t) if ti > t[0] + 0.25)
            p99 = spin[int(0.99 * (len(spin) - 1))]
            above = sum(w > 1.0 for w in spin) / len(spin)
            tail = ""
            if after is not None:
                late = rates[int(round(after / step)):]  # the windows from `after` on: their spread
                se = statistics.stdev(late) / math.sqrt(len(late)) if len(late) > 1 else float("nan")
                tail = f"; omega from {after:g} s on {omega_after(t, theta, after):.3f} ± {se:.3f}"
            print(f"{g.attrs['label'].decode()}: omega per {step:g} s: " + ", ".join(f"{w:.3f}" for w in rates) +
                  f"; |omega| 99th percentile {p99:.2f} rad/s, {above:.0%} of samples above 1 rad/s" + tail)


def crossing(points, level):
    """First f/f1 where omega reaches `level` on the rise, interpolated; None if never."""
    for (x0, w0), (x1, w1) in zip(points, points[1:]):
        if w0 < level <= w1:
            return x0 + (level - w0) * (x1 - x0) / (w1 - w0)
    return None


def report(key, rows, after=None):
    rows = sorted(rows, key=lambda r: float(r["f_over_f1"]))
    amp = float(rows[0]["amplitude"])
    means = seed_means(rows)
    pts = [(x, w) for x, w, _, _, _ in means]
    w_max, x_max = max((w, x) for x, w in pts)
    f1_theory = float(rows[0]["f1"])
    half = crossing(pts, 0.5 * w_max)
    quarter = crossing(pts, 0.25 * w_max)
    jumps = [((w1 - w0) / (x1 - x0), x0, x1) for (x0, w0), (x1, w1) in zip(pts, pts[1:])]
    steepest = max(jumps) if jumps else None
    label = ", ".join(f"{k}={v}" for k, v in key if k != "amplitude") or "-"
    print(f"\n{label}, A = {amp * 1e3:.3g} mm: f1 theory {f1_theory:.1f} Hz")
    what = f"omega from {after:g} s on" if after is not None else "omega"
    print(f"| f/f1 | {what} (rad/s) | omega/omega_max | wall s | seeds |\n|---|---|---|---|---|")
    for x, w, se, wall, n in means:
        print(f"| {x:.2f} | {w:.3f} ± {se:.3f} | {w / w_max:.2f} | {wall:.1f} | {n} |")
    walls = [float(r["wall_s"]) for r in rows]
    print(f"omega_max = {w_max:.3f} rad/s against b A = {B_SEED * amp:.3f} ({w_max / (B_SEED * amp) - 1:+.0%})")
    tip = w_max * VANE_R / (amp * x_max * f1_theory)
    print(f"the vane's tip advances {tip:.2f} A per drive cycle at omega_max ({x_max:.2f} f1)")
    if steepest is not None:
        print(f"steepest rise: {steepest[1]:.2f} -> {steepest[2]:.2f} f1 ({steepest[0]:.2f} rad/s per f1)")
    for name, x in (("omega_max/4", quarter), ("omega_max/2", half)):
        if x is not None:
            print(f"f1 (omega = {name}) = {x:.2f} f1 theory = {x * f1_theory:.1f} Hz ({x - 1:+.0%})")
        else:
            print(f"f1: omega never crosses {name} on a rise in this grid")
    print(f"wall s per point: mean {sum(walls) / len(walls):.1f}, max {max(walls):.1f}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dirs", nargs="+", metavar="DIR", help="a campaign's --out folder (holding points.csv)")
    p.add_argument("--merge", action="store_true", help="read the folders as one campaign (seeds averaged)")
    p.add_argument("--windows", type=float, metavar="S", help="omega per window of S s, from campaign.h5")
    p.add_argument("--after", type=float, metavar="T", help="omega from T s driven on (with --windows; 1 s windows if not given)")
    a = p.parse_args()
    missing = [d for d in a.dirs if not os.path.isfile(os.path.join(d, "points.csv"))]
    if missing:
        p.error(f"no points.csv in {', '.join(missing)}: give the folder a campaign wrote (its --out)")
    step = a.windows if a.windows is not None else (1.0 if a.after is not None else None)
    for paths in ([a.dirs] if a.merge else [[d] for d in a.dirs]):
        print(f"## {' + '.join(paths)}")
        for key, rows in sorted(sets_of(paths, a.after).items()):
            report(key, rows, a.after)
        for path in paths if step else []:
            windows(path, step, a.after)
    return 0


if __name__ == "__main__":
    sys.exit(main())
