#!/usr/bin/env python3
"""The probe's mean velocity in rheovane's DEM and in LAMMPS gran/hooke/history at equal fidelity
(issue 13 item 4). For every (e, f/f1) point and seed, rheovane-sim exports its initial state as a
LAMMPS data file (--write-lammps-data); both engines then settle it for the same time with the
plate at rest and drive it for the same time (bench/dem/in.seed_box.lmp for LAMMPS). The mean
velocity over the driven window is averaged over the seeds of each engine; the table gives both
means with their standard errors (seed to seed), the difference, and the difference in units of
its standard error.

  /usr/bin/python3 bench/dem/lammps_agreement.py --sim build/ci/sim-backend/tools/rheovane-sim \\
      [--seeds 12] [--time 20] [--settle 2] [--jobs 2] [--out table.md]
"""
import argparse
import concurrent.futures as cf
import math
import os
import re
import statistics as st
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
DT = 5e-4
A = 0.1
G = 10.0
POINTS = [(0.9, 0.5), (0.9, 1.5), (0.9, 6.0), (0.7, 0.5), (0.7, 1.5), (0.7, 6.0)]  # (e, f/f1): the three regimes


def kn_of(e, gamma_n=50.0):
    """The seed's (and rheovane's) kn for restitution e with gamma_n, grain mass 1 (m_eff = 1/2)."""
    l = math.log(e)
    return (math.pi ** 2 / (4 * l * l) + 0.25) * gamma_n ** 2 / 2


def run_pair(sim, e, x, seed, time_t0, settle_t0, tmp):
    f = x * math.sqrt(G / A) / (2 * math.pi)
    sets = ["--set", f"contact.e_g={e}", "--set", f"contact.e_b={e}", "--set", f"drive.frequency={f!r}",
            "--set", f"run.settle_time={settle_t0}", "--set", f"scene.seed={seed}", "--set", "effects.ledger=false",
            "--set", "observables.every=0.5", "--set", "dem.overlap_stop=0.5", "--set", "dem.overlap_warn=0.5"]
    scene = os.path.join(ROOT, "scenes", "dem-seed-box.toml")
    work = os.path.join(tmp, f"e{e}-x{x}-s{seed}")
    os.makedirs(work, exist_ok=True)
    data = os.path.join(work, "box.data")
    subprocess.run([sim, scene, "--steps", "0", "--no-settle", "--quiet", *sets, "--write-lammps-data", data],
                   check=True, capture_output=True, text=True)
    out = subprocess.run([sim, scene, "--time", str(time_t0), "--quiet", "--threads", "1", *sets],
                         check=True, capture_output=True, text=True).stdout
    v_sim = float(re.search(r"probe mean velocity ([-0-9.eE+]+)", out).group(1))
    steps = int(round(time_t0 / DT))
    lmp = subprocess.run(["lmp", "-in", os.path.join(HERE, "in.seed_box.lmp"), "-var", "data", data, "-var", "nsteps",
                          str(steps), "-var", "A", str(A), "-var", "period", repr(1.0 / f), "-var", "kn", repr(kn_of(e)),
                          "-var", "settle", str(int(round(settle_t0 / DT))), "-log", os.path.join(work, "log.lammps"),
                          "-screen", "none"], check=True, capture_output=True, text=True, cwd=work,
                         env={**os.environ, "OMP_NUM_THREADS": "1"})
    log = open(os.path.join(work, "log.lammps")).read()
    x0 = float(re.findall(r"^probe_x_start ([-0-9.eE+]+)", log, re.M)[-1])
    x1 = float(re.findall(r"^probe_x_end ([-0-9.eE+]+)", log, re.M)[-1])
    return e, x, seed, v_sim, (x1 - x0) / time_t0


def mean_se(v):
    return st.mean(v), (st.stdev(v) / math.sqrt(len(v)) if len(v) > 1 else float("nan"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim", required=True)
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--time", type=float, default=20.0, help="driven t0 per run")
    ap.add_argument("--settle", type=float, default=2.0, help="t0 with the plate at rest first")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", help="also write the table here")
    a = ap.parse_args()
    results = {}
    with tempfile.TemporaryDirectory(prefix="rheovane-lammps-") as tmp, cf.ThreadPoolExecutor(a.jobs) as pool:
        jobs = [pool.submit(run_pair, os.path.abspath(a.sim), e, x, s, a.time, a.settle, tmp)
                for e, x in POINTS for s in range(1, a.seeds + 1)]
        for j in cf.as_completed(jobs):
            e, x, s, vs, vl = j.result()
            results.setdefault((e, x), []).append((vs, vl))
            print(f"e = {e}, f/f1 = {x}, seed {s}: rheovane {vs:.4f}, LAMMPS {vl:.4f} d/t0", flush=True)
    lines = [f"{a.seeds} seeds per point, {a.settle:g} t0 settled, {a.time:g} t0 driven, A = {A} d, F = 500, mu = 0.5; "
             "errors are the seeds' standard errors", "",
             "| e | f/f1 | rheovane v (d/t0) | LAMMPS v (d/t0) | difference | difference / its SE | relative |",
             "|---|---|---|---|---|---|---|"]
    for e, x in POINTS:
        vs = [r[0] for r in results[(e, x)]]
        vl = [r[1] for r in results[(e, x)]]
        ms, ss = mean_se(vs)
        ml, sl = mean_se(vl)
        d, sd = ms - ml, math.hypot(ss, sl)
        rel = d / ml if abs(ml) > 1e-12 else float("nan")
        lines.append(f"| {e} | {x:g} | {ms:.4f} ± {ss:.4f} | {ml:.4f} ± {sl:.4f} | {d:+.4f} ± {sd:.4f} | {d / sd:+.2f} | {rel:+.1%} |")
    text = "\n".join(lines)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
