#!/usr/bin/python3
"""PSD time against length, rheovane's welch() next to scipy.signal.welch in the same run.

    /usr/bin/python3 bench/analysis/psd_vs_scipy.py build/release/bench/analysis/rheovane_psd_timing

Same input kind (Gaussian noise), fs = 1000, nperseg = 1024, Hann, constant detrend, density.
Prints a Markdown table (n, rheovane s, scipy s, scipy / rheovane).
"""
import subprocess
import sys
import timeit

import numpy as np
import scipy
import scipy.signal as sig

LENGTHS = [4096, 65536, 1 << 20, 1 << 23]
NPERSEG = 1024


def time_scipy(n):
    x = np.random.default_rng(n).standard_normal(n)
    f = lambda: sig.welch(x, fs=1000.0, nperseg=NPERSEG)
    t = timeit.Timer(f)
    loops, _ = t.autorange()  # at least 0.2 s per run
    return min(t.repeat(repeat=5, number=loops)) / loops


def main():
    exe = sys.argv[1] if len(sys.argv) > 1 else "build/release/bench/analysis/rheovane_psd_timing"
    out = subprocess.run([exe, str(NPERSEG)] + [str(n) for n in LENGTHS], check=True, capture_output=True, text=True).stdout
    cpp = {}
    for line in out.strip().splitlines()[1:]:
        n, _, s = line.split(",")
        cpp[int(n)] = float(s)
    print(f"scipy {scipy.__version__}, numpy {np.__version__}; nperseg {NPERSEG}, hann, constant, density")
    print()
    print("| samples | rheovane welch (s) | scipy.signal.welch (s) | scipy / rheovane |")
    print("|---:|---:|---:|---:|")
    for n in LENGTHS:
        s = time_scipy(n)
        print(f"| {n} | {cpp[n]:.3e} | {s:.3e} | {s / cpp[n]:.1f} |")


if __name__ == "__main__":
    main()
