#!/usr/bin/python3
"""The emulated rig's fluidization frequency against the seed's f1 = sqrt(g/A)/2pi (issue 13 item 5).

Steel on the 2600-grain rig (scenes/dem-rig-steel.toml, the material's contact stiffness), the motor
at 3 V, A = 0.026 mm (f1 = 97.8 Hz), through `rheovane-sim campaign`: the vane's omega at 0.8, 0.9,
1.1 and 1.25 f1, 2 s driven each (the points of scenes/campaigns/rig-f1-amplitudes.toml). The rise
(omega reaching half its largest value) must lie between 0.9 and 1.1 f1, i.e. f1 within 10 % of
theory, and the vane must be nearly still below it. About 5 minutes on this machine: label slow.

    rig_f1_test.py --sim build/ci/sim-backend/tools/rheovane-sim --source-dir .
"""
import argparse
import csv
import os
import subprocess
import sys
import tempfile

SPEC = """scene = "{scene}"
[set]
"rig.motor_voltage_v" = 3.0
"run.settle_time" = 0.3
[grid]
"drive.amplitude_m" = [2.6e-5]
"drive.f_over_f1" = [0.8, 0.9, 1.1, 1.25]
[stop]
time = 2.0
[transient]
block = 0.05
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim", required=True)
    ap.add_argument("--source-dir", required=True)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        spec = os.path.join(tmp, "f1.toml")
        with open(spec, "w") as f:
            f.write(SPEC.format(scene=os.path.join(a.source_dir, "scenes", "dem-rig-steel.toml")))
        r = subprocess.run([a.sim, "campaign", spec, "--out", os.path.join(tmp, "out"), "--quiet"],
                           capture_output=True, text=True, timeout=1500)
        if r.returncode != 0:
            print(f"FAIL: the campaign ended with rc {r.returncode}: {r.stderr.strip()[-500:]}")
            return 1
        rows = list(csv.DictReader(open(os.path.join(tmp, "out", "points.csv"))))
    omega = {round(float(row["f_over_f1"]), 2): float(row["value"]) for row in rows}
    print("omega (rad/s) against f/f1:", omega)
    half = 0.5 * max(omega[1.1], omega[1.25])
    failures = []
    if not (omega[0.8] < half and omega[0.9] < half):
        failures.append(f"below f1 the vane must turn at less than half its fluidized speed {half:.3f}")
    if not omega[1.1] >= half:
        failures.append(f"at 1.1 f1 the bed must be fluidized (omega >= {half:.3f})")
    for msg in failures:
        print("FAIL:", msg)
    if not failures:
        print("f1 lies between 0.9 and 1.1 of sqrt(g/A)/2pi")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
