#!/usr/bin/env python3
"""Runs one command and checks what ctest's PASS_REGULAR_EXPRESSION alone cannot: its exit code,
the regular expression on its output (stdout and stderr together), and, with --h5 PATH, that the
HDF5 file it wrote opens and holds finite samples under /entry/data.
Usage: run_expect.py --rc N --expect REGEX [--h5 PATH] -- COMMAND ARGS..."""
import argparse
import math
import os
import re
import subprocess
import sys


def check_h5(path):
    import h5py
    with h5py.File(path, "r") as f:
        data = f["entry/data"]
        n = data["time"].shape[0]
        assert n >= 2, f"{path}: {n} samples in /entry/data/time"
        for name, ds in data.items():
            values = ds[()]
            assert ds.shape == (n,), f"{name}: shape {ds.shape}, expected ({n},)"
            assert all(math.isfinite(float(x)) for x in values), f"{name} holds a non-finite value"
        t = data["time"][()]
        assert all(b > a for a, b in zip(t, t[1:])), "time is not increasing"
    return n


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--rc", type=int, required=True)
    p.add_argument("--expect", required=True)
    p.add_argument("--h5")
    p.add_argument("command", nargs=argparse.REMAINDER)
    a = p.parse_args()
    cmd = a.command[1:] if a.command and a.command[0] == "--" else a.command
    if a.h5 and os.path.exists(a.h5):
        os.remove(a.h5)
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=110)
    sys.stdout.write(r.stdout)
    if r.returncode != a.rc:
        sys.exit(f"FAIL: exit code {r.returncode}, expected {a.rc}")
    if not re.search(a.expect, r.stdout):
        sys.exit(f"FAIL: the output does not match {a.expect!r}")
    if a.h5:
        print(f"{a.h5}: {check_h5(a.h5)} samples under /entry/data, all finite")
    print("ok")


if __name__ == "__main__":
    main()
