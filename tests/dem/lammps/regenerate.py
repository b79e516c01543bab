#!/usr/bin/env python3
"""Every LAMMPS reference value the DEM tests use, from the decks in this folder.

  regenerate.py               runs `lmp` on each case and writes logs/CASE.log (commit them)
  regenerate.py --check-typed checks that each value typed into collision_test.cpp equals the
                              E_RESULT of its committed log (to 1e-12: the logs print 15 digits),
                              and that every log is used by an assertion
  regenerate.py --rerun       runs `lmp` again into a temporary folder and checks each result
                              against the committed log (to 1e-12)

A case is (deck, kn, dt, gap): the gap between the grains at the start (grain-grain) sets where the
first touch falls between two steps; the steps are int((gap + 0.15) / dt), as the test computes them.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
TEST = os.path.join(HERE, "..", "collision_test.cpp")
TOLERANCE = 1e-12

# (name, deck, kn, dt, gap): gap None for the wall deck (the grain starts 0.05 above the floor).
CASES = [
    ("gg_kn2e5_dt5e-4", "in.collision", "2e5", "5e-4", 0.05),
    ("gg_kn2e5_dt1e-4", "in.collision", "2e5", "1e-4", 0.05),
    ("gg_kn2e5_dt1e-5", "in.collision", "2e5", "1e-5", 0.05),
    ("gg_kn2e4_dt5e-4", "in.collision", "2e4", "5e-4", 0.05),
    ("gg_kn2e4_dt1e-4", "in.collision", "2e4", "1e-4", 0.05),
    # The touch just after a step (phase 1e-6 of a step): the top of the touch-phase band.
    ("gg_kn2e5_dt5e-4_phase1e-6", "in.collision", "2e5", "5e-4", 0.002 + 5e-4 * 1e-6),
    ("gg_kn2e5_dt1e-4_phase1e-6", "in.collision", "2e5", "1e-4", 0.002 + 1e-4 * 1e-6),
    ("gg_kn2e4_dt5e-4_phase1e-6", "in.collision", "2e4", "5e-4", 0.002 + 5e-4 * 1e-6),
    ("gg_kn2e4_dt1e-4_phase1e-6", "in.collision", "2e4", "1e-4", 0.002 + 1e-4 * 1e-6),
    ("gw_kn2e5_dt5e-4", "in.wall_collision", "2e5", "5e-4", None),
    ("gw_kn2e5_dt1e-4", "in.wall_collision", "2e5", "1e-4", None),
    ("gw_kn2e5_dt1e-5", "in.wall_collision", "2e5", "1e-5", None),
]

# How collision_test.cpp names each case: grain_grain_e(KN, DT), touch_at_phase(KN, DT, 1e-6),
# grain_wall_e(KN, DT), each inside EXPECT_NEAR(call, VALUE, TOL).
CALL = re.compile(r"EXPECT_NEAR\((grain_grain_e|grain_wall_e|touch_at_phase)\(([^)]*)\),\s*([0-9.eE+-]+),\s*([0-9.eE+-]+)\)")


def steps(dt, gap):
    return int(((gap if gap is not None else 0.05) + 0.15) / float(dt))


def deck_text(deck, kn, dt, gap):
    with open(os.path.join(HERE, deck)) as f:
        text = f.read()
    text = text.replace("KN", kn).replace("DT", dt).replace("NSTEP", str(steps(dt, gap)))
    if gap is not None:
        text = text.replace("X2", repr(1.0 + gap))
    return text


def run_case(case, out_dir):
    name, deck, kn, dt, gap = case
    inp = os.path.join(out_dir, name + ".in")
    log = os.path.join(out_dir, name + ".log")
    with open(inp, "w") as f:
        f.write(deck_text(deck, kn, dt, gap))
    r = subprocess.run(["lmp", "-in", inp, "-log", log, "-screen", "none"], cwd=out_dir,
                       capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        sys.exit(f"lmp failed on {name}: {r.stderr or r.stdout}")
    os.remove(inp)
    return read_result(log)


def read_result(log):
    with open(log) as f:
        for line in f:
            if line.startswith("E_RESULT "):
                return float(line.split()[1])
    sys.exit(f"{log}: no E_RESULT line")


def logs_dir():
    return os.path.join(HERE, "logs")


def regenerate():
    os.makedirs(logs_dir(), exist_ok=True)
    for case in CASES:
        print(f"{case[0]:28s} e = {run_case(case, logs_dir())!r}")


def rerun():
    with tempfile.TemporaryDirectory() as tmp:
        bad = 0
        for case in CASES:
            got = run_case(case, tmp)
            want = read_result(os.path.join(logs_dir(), case[0] + ".log"))
            ok = abs(got - want) <= TOLERANCE
            bad += not ok
            print(f"{case[0]:28s} lmp {got!r} log {want!r} {'ok' if ok else 'DIFFERS'}")
        if bad:
            sys.exit(f"{bad} case(s) differ from the committed logs: run regenerate.py and review the diff")


def case_of(func, args):
    parts = [a.strip() for a in args.split(",")]
    kn, dt = float(parts[0]), float(parts[1])
    for name, deck, ckn, cdt, gap in CASES:
        if float(ckn) != kn or float(cdt) != dt:
            continue
        if func == "grain_wall_e" and deck == "in.wall_collision":
            return name
        if func == "grain_grain_e" and deck == "in.collision" and gap == 0.05 and len(parts) == 2:
            return name
        if func == "touch_at_phase" and deck == "in.collision" and gap != 0.05 and float(parts[2]) == 1e-6:
            return name
    return None


def check_typed():
    with open(TEST) as f:
        source = f.read()
    used, bad = set(), 0
    for m in CALL.finditer(source):
        func, args, value, tol = m.group(1), m.group(2), float(m.group(3)), float(m.group(4))
        name = case_of(func, args)
        if name is None or tol > 1e-6:
            continue  # an assertion against the analytic formula or the band, not a LAMMPS value
        want = read_result(os.path.join(logs_dir(), name + ".log"))
        used.add(name)
        ok = abs(value - want) <= TOLERANCE
        bad += not ok
        print(f"{func}({args}) typed {value!r}, logs/{name}.log {want!r}: {'ok' if ok else 'DIFFERS'}")
    unused = [c[0] for c in CASES if c[0] not in used]
    if unused:
        print("logs no assertion uses:", ", ".join(unused))
    if bad or unused:
        sys.exit(f"{bad} typed value(s) differ from the logs, {len(unused)} log(s) unused")
    print(f"all {len(used)} LAMMPS values typed into collision_test.cpp equal their logs to {TOLERANCE}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--check-typed", action="store_true")
    p.add_argument("--rerun", action="store_true")
    a = p.parse_args()
    if a.check_typed:
        check_typed()
    elif a.rerun:
        if not shutil.which("lmp"):
            sys.exit("lmp not found: apt-get install lammps")
        rerun()
    else:
        regenerate()


if __name__ == "__main__":
    main()
