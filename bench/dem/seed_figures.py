#!/usr/bin/env python3
"""The seed's simulation figures from the campaigns of bench/dem/seed_results.sh (issue 13 item 3).

Reads OUT/fig4 and OUT/amplitudes (points.csv and each point's series in campaign.h5) and writes
  OUT/images/fig4.png         v against f/f1, one curve per (e_g, e_b), error bars (steady state)
  OUT/images/fig4_short.png   the same from the first 10 t0 of each run (the start-up transient)
  OUT/images/supplement.png   bottom share of the dissipation, coordination, E_rot/E_tra against f/f1
  OUT/images/amplitudes.png   v against f/f1 at A = 0.05, 0.1, 0.2 d
  OUT/results.md              the tables: per set v_max, f^max, f2 with its error, the inset's fit,
                              the bottom's share, f1 per amplitude, cost
f2 is where v falls to 0.25 v_max above f^max, interpolated linearly between the bracketing points;
its error propagates the two points' standard errors through that interpolation.
"""
import argparse
import csv
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

SHORT_T0 = 10.0  # the start-up window the earlier short-run tables used


def read_points(folder):
    with open(os.path.join(folder, "points.csv")) as f:
        rows = list(csv.DictReader(f))
    with h5py.File(os.path.join(folder, "campaign.h5")) as h:
        for r in rows:
            entry = h.get(f"point_{int(r['index']):04d}/data")
            r["short_v"] = float("nan")
            if entry is not None and "probe_x" in entry:
                t, x = entry["time"][:], entry["probe_x"][:]
                k = np.searchsorted(t, t[0] + SHORT_T0)
                if k < len(t):
                    r["short_v"] = (x[k] - x[0]) / (t[k] - t[0])
    return rows


def num(r, key):
    v = r.get(key, "")
    return float(v) if v not in ("", None) else float("nan")


def sets_of(rows, keys):
    out = {}
    for r in rows:
        label = tuple(r[k] for k in keys)
        out.setdefault(label, []).append(r)
    for label in out:
        out[label].sort(key=lambda r: num(r, "f_over_f1"))
    return out


def f2_of(x, v, se):
    """f2: v falls to 0.25 v_max above f^max (linear between the bracketing points), with its error."""
    i_max = int(np.nanargmax(v))
    vmax = v[i_max]
    target = 0.25 * vmax
    for i in range(i_max, len(v) - 1):
        if v[i] >= target > v[i + 1]:
            frac = (v[i] - target) / (v[i] - v[i + 1])
            f2 = x[i] + frac * (x[i + 1] - x[i])
            slope = (v[i + 1] - v[i]) / (x[i + 1] - x[i])
            err = np.hypot(se[i] * (1 - frac), se[i + 1] * frac) / abs(slope) if slope != 0 else float("nan")
            return f2, err, x[i_max], vmax
    return float("nan"), float("nan"), x[i_max], vmax


def label_of(set_key):
    eg, eb = set_key
    return f"e_g = {eg}, e_b = {eb}"


def fig4(rows, images, field, fname, title, normalise=True):
    sets = sets_of(rows, ["contact.e_g", "contact.e_b"])
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for key, pts in sets.items():
        x = np.array([num(r, "f_over_f1") for r in pts])
        v = np.array([num(r, field) if field != "short_v" else r["short_v"] for r in pts])
        se = np.array([num(r, "stderr") for r in pts]) if field == "value" else np.zeros_like(v)
        scale = np.nanmax(v) if normalise else 1.0
        ax.errorbar(x, v / scale, yerr=se / abs(scale), marker="o", capsize=3, label=label_of(key))
    ax.set_xscale("log")
    if normalise:
        ax.axhline(0.25, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("f / f1   (f1 = sqrt(g/A)/2pi)")
    ax.set_ylabel("v / v_max" if normalise else "v (d/t0)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(images, fname), dpi=110)
    plt.close(fig)
    return sets


def supplement(rows, images):
    sets = sets_of(rows, ["contact.e_g", "contact.e_b"])
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    for key, pts in sets.items():
        x = [num(r, "f_over_f1") for r in pts]
        axes[0].plot(x, [num(r, "bottom_share") for r in pts], marker="o", label=label_of(key))
        axes[1].plot(x, [num(r, "coordination") for r in pts], marker="o")
        axes[2].plot(x, [num(r, "erot_over_etra") for r in pts], marker="o")
    for ax, name in zip(axes, ["bottom / (bottom + bulk) dissipation", "coordination number", "E_rot / E_tra"]):
        ax.set_xscale("log")
        ax.set_xlabel("f / f1")
        ax.set_title(name, fontsize=10)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(images, "supplement.png"), dpi=110)
    plt.close(fig)


def amplitudes(amp_rows, fig4_rows, images):
    rows = list(amp_rows) + [r for r in fig4_rows if r["contact.e_g"] == "0.9" and r["contact.e_b"] == "0.9"]
    for r in rows:
        r.setdefault("drive.amplitude", f"{num(r, 'amplitude'):g}")
    by_a = sets_of(rows, ["drive.amplitude"])
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    out = []
    for (a,), pts in sorted(by_a.items(), key=lambda kv: float(kv[0][0])):
        x = np.array([num(r, "f_over_f1") for r in pts])
        v = np.array([num(r, "value") for r in pts])
        se = np.array([num(r, "stderr") for r in pts])
        ax.errorbar(x, v, yerr=se, marker="o", capsize=3, label=f"A = {a} d")
        # f1 measured: the first f/f1 whose v is 3 standard errors above zero and above 10 % of its v_max
        moving = [i for i in range(len(v)) if v[i] > 3 * se[i] and v[i] > 0.1 * np.nanmax(v)]
        out.append((a, x[moving[0]] if moving else float("nan"), x[moving[0] - 1] if moving and moving[0] > 0 else float("nan"),
                    num(pts[0], "f1"), pts))
    ax.set_xscale("log")
    ax.set_xlabel("f / f1 (theory)")
    ax.set_ylabel("v (d/t0)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(images, "amplitudes.png"), dpi=110)
    plt.close(fig)
    return out


def fit_slope(xs, ys, es):
    """Weighted least squares y = a x + b; returns a, its error, b, its error."""
    x, y, e = map(np.asarray, (xs, ys, es))
    w = 1.0 / np.where(e > 0, e, np.nan) ** 2
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(w)
    if ok.sum() < 2:
        return (float("nan"),) * 4
    x, y, w = x[ok], y[ok], w[ok]
    if ok.sum() == 2:
        a = (y[1] - y[0]) / (x[1] - x[0])
        return a, float("nan"), y[0] - a * x[0], float("nan")
    A = np.vstack([x, np.ones_like(x)]).T
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    a, b = cov @ (A.T @ (w * y))
    return a, np.sqrt(cov[0, 0]), b, np.sqrt(cov[1, 1])


def results_table(sets, amp, rows, amp_rows, out_dir):
    lines = ["## Fig. 4: per set (steady state after the MSER-5 cut; the first 10 t0 beside it)", "",
             "| e_g | e_b | v_max (d/t0) | f^max/f1 | f2/f1 | v_max first 10 t0 | f^max/f1 first 10 t0 | f2/f1 first 10 t0 | worst SE / v_max |",
             "|---|---|---|---|---|---|---|---|---|"]
    inset = []
    for key, pts in sets.items():
        x = np.array([num(r, "f_over_f1") for r in pts])
        v = np.array([num(r, "value") for r in pts])
        se = np.array([num(r, "stderr") for r in pts])
        f2, f2e, fmax, vmax = f2_of(x, v, se)
        vs = np.array([r["short_v"] for r in pts])
        f2s, _, fmaxs, vmaxs = f2_of(x, vs, np.zeros_like(vs))
        lines.append(f"| {key[0]} | {key[1]} | {vmax:.4g} | {fmax:g} | {f2:.3g} ± {f2e:.2g} | {vmaxs:.3g} | {fmaxs:g} | {f2s:.3g} | "
                     f"{np.nanmax(se) / abs(vmax):.2f} |")
        if key[0] == key[1]:
            e = float(key[0])
            inset.append((1.0 / (1.0 - e * e), f2, f2e, f2s))
    lines += ["", "## The inset: f2/f1 against (1 - e^2)^-1 for e_g = e_b", "",
              "| (1-e^2)^-1 | f2/f1 (steady) | f2/f1 (first 10 t0) |", "|---|---|---|"]
    for x, f2, f2e, f2s in sorted(inset):
        lines.append(f"| {x:.3f} | {f2:.3g} ± {f2e:.2g} | {f2s:.3g} |")
    a, ae, b, be = fit_slope([i[0] for i in inset], [i[1] for i in inset], [i[2] for i in inset])
    a2, _, b2, _ = fit_slope([i[0] for i in inset], [i[3] for i in inset], [1.0 for _ in inset])
    lines += ["", f"Fit f2/f1 = a (1-e^2)^-1 + b, steady state: a = {a:.3g} ± {ae:.2g}, b = {b:.3g} ± {be:.2g}; "
              f"first 10 t0: a = {a2:.3g}, b = {b2:.3g}. The seed: f2/f1 proportional to (1-e^2)^-1 (a > 0, b ~ 0).", ""]
    lines += ["## Dissipation at the bottom: its share of the dissipated energy per point (steady state)", "",
              "| f/f1 | " + " | ".join(label_of(k) for k in sets) + " |", "|---|" + "---|" * len(sets)]
    xs = sorted({num(r, "f_over_f1") for r in rows})
    for x in xs:
        cells = []
        for pts in sets.values():
            m = [r for r in pts if num(r, "f_over_f1") == x]
            cells.append(f"{num(m[0], 'bottom_share'):.2f}" if m else "")
        lines.append(f"| {x:g} | " + " | ".join(cells) + " |")
    lines += ["", "## f1 against sqrt(g/A)/2pi (e = 0.9)", "",
              "| A (d) | f1 theory (1/t0) | first f/f1 with v > 3 SE and > 0.1 v_max | the point below it |", "|---|---|---|---|"]
    for a_, first, below, f1, _ in amp:
        lines.append(f"| {a_} | {f1:.4g} | {first:g} | {below:g} |")
    wall = sum(num(r, "wall_s") for r in rows + amp_rows)
    t = sum(num(r, "t_driven") for r in rows + amp_rows)
    refused = [r for r in rows + amp_rows if r["stop"] == "refused"]
    lines += ["", f"Cost: {len(rows) + len(amp_rows)} points, {t:.0f} t0 driven in all, {wall:.0f} CPU-thread s "
              f"({t / wall:.2f} t0 per s); {len(refused)} refused by the DEM" +
              ("".join(f"; {r['contact.e_g'] if 'contact.e_g' in r else ''} f/f1 = {r['f_over_f1']}: {r['detail'][:90]}" for r in refused)), ""]
    with open(os.path.join(out_dir, "results.md"), "w") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", help="the folder bench/dem/seed_results.sh wrote (fig4/, amplitudes/)")
    ap.add_argument("--images", help="where the PNGs go (default OUT/images)")
    a = ap.parse_args()
    images = a.images or os.path.join(a.out, "images")
    os.makedirs(images, exist_ok=True)
    rows = read_points(os.path.join(a.out, "fig4"))
    amp_rows = read_points(os.path.join(a.out, "amplitudes"))
    # In steady state v_max is close to 0 for most sets, so v/v_max would only magnify noise: v itself.
    sets = fig4(rows, images, "value", "fig4.png", "steady state (after the MSER-5 cut), A = 0.1 d", normalise=False)
    fig4(rows, images, "short_v", "fig4_short.png", f"first {SHORT_T0:g} t0 after the drive starts, A = 0.1 d")
    supplement(rows, images)
    amp = amplitudes(amp_rows, rows, images)
    results_table(sets, amp, rows, amp_rows, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
