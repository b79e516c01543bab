#!/usr/bin/env python3
"""rheovane-sim campaign end to end, on a small seed box (a few seconds of CPU in all):
- a campaign writes one result per point, points.csv and a NeXus campaign.h5 (an entry per point,
  a summary NXdata per set);
- killed part-way and rerun with the same command, it runs only what is missing, and the results
  equal those of a campaign that was never killed;
- a point run alone (its values in [set]) has the same series, bit for bit, as in the campaign;
- under mpirun -np 2 (when built with MPI) both ranks compute points, and every result is the same
  bit for bit as on one rank;
- a bad spec is refused with the file, the line and the key;
- on a rig scene the observable is the vane's omega (rad/s), with f and f1 in Hz.
"""
import argparse
import csv
import glob
import os
import signal
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

SPEC = """scene = "{scene}"
[set]
"run.settle_time" = 0.5
"box.grains" = 400
[grid]
"drive.f_over_f1" = [1.0, 3.0]
"contact.e_g" = [0.9, 0.88]
seeds = [1, 2]
[stop]
time = 8
[transient]
block = 0.25
"""

ALONE = """scene = "{scene}"
[set]
"run.settle_time" = 0.5
"box.grains" = 400
"drive.f_over_f1" = 3.0
"contact.e_g" = 0.88
[grid]
seeds = [2]
[stop]
time = 8
[transient]
block = 0.25
"""

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180, **kw)


def rows_without_wall(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("wall_s")
    return rows


def series(path):
    with h5py.File(path) as f:
        d = f["entry/data"]
        return {k: d[k][:] for k in d}


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def same_series(a, b):
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_campaign_files(sim, spec, out):
    r = run([sim, "campaign", spec, "--out", out])
    check(r.returncode == 0, f"a campaign runs (rc {r.returncode}: {r.stderr.strip()[-300:]})")
    rows = rows_without_wall(os.path.join(out, "points.csv"))
    check(len(rows) == 8, f"points.csv has one row per point ({len(rows)})")
    check(all(r["observable"] == "v" and r["value"] != "" and r["stderr"] != "" for r in rows), "every row has v and its error")
    check({r["drive.f_over_f1"] for r in rows} == {"1.0", "3.0"} and {r["seed"] for r in rows} == {"1", "2"},
          "rows carry their grid values and seeds")
    f1 = {round(float(r["f1"]), 6) for r in rows}
    check(f1 == {round((10 / 0.1) ** 0.5 / (2 * np.pi), 6)}, f"f1 = sqrt(g/A)/2pi for the box ({f1})")
    freq = sorted({round(float(r["frequency"]) / float(r["f1"]), 9) for r in rows})
    check(freq == [1.0, 3.0], f"drive.f_over_f1 sets the frequency to f/f1 times f1 ({freq})")
    with h5py.File(os.path.join(out, "campaign.h5")) as f:
        entries = [k for k in f if k.startswith("point_")]
        check(len(entries) == 8 and all(text(f[k].attrs["NX_class"]) == "NXentry" for k in entries), "campaign.h5: an NXentry per point")
        check("probe_x" in f["point_0000/data"], "each point's entry holds its series")
        sets = [k for k in f["summary"] if k.startswith("set_")]
        check(len(sets) == 2, f"a summary NXdata per set (e_g = 0.9, 0.88): {sets}")
        s0 = f["summary/set_0"]
        check(text(s0.attrs["NX_class"]) == "NXdata" and text(s0.attrs["signal"]) == "value" and list(s0["seeds"][:]) == [2, 2],
              "the set's signal is the mean over its 2 seeds")
        check(list(s0["drive_f_over_f1"][:]) == [1.0, 3.0], "against f/f1")
    return rows


def test_resume(sim, spec, out, reference):
    proc = subprocess.Popen([sim, "campaign", spec, "--out", out], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline and len(glob.glob(os.path.join(out, "points", "*.json"))) < 2 and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(glob.glob(os.path.join(out, "points", "*.json")))
    check(2 <= done < 8, f"killed part-way: {done} of 8 points stored")
    check(not os.path.exists(os.path.join(out, "points.csv")), "no summary from a killed campaign")
    r = run([sim, "campaign", spec, "--out", out])
    check(r.returncode == 0, f"the same command again finishes it (rc {r.returncode})")
    check(f"{done} done before, {8 - done} to run" in r.stdout, f"and runs only what was missing: {r.stdout.splitlines()[:1]}")
    check(rows_without_wall(os.path.join(out, "points.csv")) == reference, "with the results of a campaign never killed")


def test_alone(sim, tmp, scene, out):
    spec = os.path.join(tmp, "alone.toml")
    with open(spec, "w") as f:
        f.write(ALONE.format(scene=scene))
    r = run([sim, "campaign", spec, "--out", os.path.join(tmp, "alone")])
    check(r.returncode == 0, "a one-point campaign runs")
    alone = glob.glob(os.path.join(tmp, "alone", "points", "*.h5"))
    with h5py.File(os.path.join(out, "campaign.h5")) as f:
        label = "drive.f_over_f1=3.0 contact.e_g=0.88 seed=2"
        entry = next(k for k in f if k.startswith("point_") and text(f[k].attrs["label"]) == label)
        pid = text(f[entry].attrs["id"])
    check(len(alone) == 1 and same_series(series(alone[0]), series(os.path.join(out, "points", pid + ".h5"))),
          "a point alone has the same series, bit for bit, as in the campaign")


def test_mpi(sim, mpirun, spec, out, reference_dir):
    r = run([mpirun, "--allow-run-as-root", "--oversubscribe", "-np", "2", sim, "campaign", spec, "--out", out])
    check(r.returncode == 0, f"mpirun -np 2 runs the campaign (rc {r.returncode}: {r.stderr.strip()[-400:]})")
    check("[rank 0]" in r.stdout and "[rank 1]" in r.stdout, "both ranks compute points, rank 0 included")
    check("on 2 ranks" in r.stdout, "the summary says 2 ranks")
    ref = rows_without_wall(os.path.join(reference_dir, "points.csv"))
    check(rows_without_wall(os.path.join(out, "points.csv")) == ref, "the results equal one rank's")
    same = all(same_series(series(p), series(os.path.join(reference_dir, "points", os.path.basename(p))))
               for p in glob.glob(os.path.join(out, "points", "*.h5")))
    check(same, "every point's series equals one rank's, bit for bit")


RIG = """scene = "{scene}"
[set]
"rig.motor_voltage_v" = 3.0
"run.settle_time" = 0.1
[grid]
"drive.f_over_f1" = [2.0]
[stop]
time = 0.2
[transient]
block = 0.02
"""


def test_rig_scene(sim, tmp, source_dir):
    """On the rig's geometry the observable is the vane's omega in rad/s, times and f in SI."""
    spec = os.path.join(tmp, "rig.toml")
    with open(spec, "w") as f:
        f.write(RIG.format(scene=os.path.join(source_dir, "scenes", "dem-rig-quick.toml")))
    r = run([sim, "campaign", spec, "--out", os.path.join(tmp, "rig")])
    check(r.returncode == 0, f"a rig campaign runs (rc {r.returncode}: {r.stderr.strip()[-300:]})")
    rows = rows_without_wall(os.path.join(tmp, "rig", "points.csv"))
    ok = len(rows) == 1 and rows[0]["observable"] == "omega" and rows[0]["time_unit"] == "s"
    f1 = (9.81 / 26e-6) ** 0.5 / (2 * np.pi)
    check(ok and abs(float(rows[0]["f1"]) - f1) < 1e-6 * f1 and abs(float(rows[0]["frequency"]) - 2 * f1) < 1e-6 * f1,
          f"the rig's row: omega, seconds, f1 = sqrt(g/A)/2pi = {f1:.2f} Hz, f = 2 f1 ({rows[0] if rows else None})")


def test_bad_spec(sim, tmp, scene):
    spec = os.path.join(tmp, "bad.toml")
    with open(spec, "w") as f:
        f.write(f'scene = "{scene}"\n[grid]\n"contact.e_g" = [0.9]\n[stop]\ntmie = 5\n')
    r = run([sim, "campaign", spec, "--out", os.path.join(tmp, "bad")])
    check(r.returncode == 2 and "bad.toml:5: key 'stop.tmie': unknown key" in r.stderr, f"a typo is refused: {r.stderr.strip()}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim", required=True)
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--mpirun")
    a = ap.parse_args()
    scene = os.path.join(a.source_dir, "scenes", "dem-seed-box.toml")
    with tempfile.TemporaryDirectory() as tmp:
        spec = os.path.join(tmp, "tiny.toml")
        with open(spec, "w") as f:
            f.write(SPEC.format(scene=scene))
        one = os.path.join(tmp, "one")
        reference = test_campaign_files(a.sim, spec, one)
        test_resume(a.sim, spec, os.path.join(tmp, "killed"), reference)
        test_alone(a.sim, tmp, scene, one)
        if a.mpirun:
            test_mpi(a.sim, a.mpirun, spec, os.path.join(tmp, "mpi"), one)
        else:
            print("skip mpirun: this build has no MPI")
        test_bad_spec(a.sim, tmp, scene)
        test_rig_scene(a.sim, tmp, a.source_dir)
    if failures:
        print(f"{len(failures)} failed")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
