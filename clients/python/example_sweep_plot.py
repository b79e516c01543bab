#!/usr/bin/env python3
"""Worked example: run a sweep on the (emulated) rig with the Python client and plot omega(f)
from the run file with h5py and matplotlib, with the error bars, the regimes and f1 against the
theory line sqrt(g/A)/2pi.

    rheovaned --emulate scenes/surrogate-steel.toml &          # prints its URL
    /usr/bin/python3 clients/python/example_sweep_plot.py --url http://127.0.0.1:7410 -o omega.png
"""
import argparse
import math
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")  # files, not windows
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rheovane_client import Client  # noqa: E402

COLOURS = {"frictional": "tab:blue", "fluidized": "tab:red", "recovered": "tab:green"}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--url", default="http://127.0.0.1:7410")
    p.add_argument("--amplitude-mm", type=float, default=0.026)
    p.add_argument("--freq", default="60:200:10", help="start:stop:step in Hz")
    p.add_argument("--dwell", type=float, default=1.0)
    p.add_argument("-o", "--out", default="omega_f.png")
    a = p.parse_args()

    rig = Client(a.url)
    run = rig.sweep(amplitude_mm=a.amplitude_mm, freq=a.freq, dwell_s=a.dwell)
    print(f"run {run['id']} [{run['state']}], {len(run['points'])} points, file {run['file']}")

    with h5py.File(run["file"]) as f:
        data = f["entry/data"]
        freq = data["frequency"][()]
        omega = data["omega"][()]
        err = data["omega_errors"][()]
        regime = [r.decode() if isinstance(r, bytes) else r for r in data["regime"][()]]
        amplitude_mm = f["entry"].attrs["amplitude_mm"]

    fig, ax = plt.subplots(figsize=(3.4, 2.6), dpi=200)  # one journal column
    for name, colour in COLOURS.items():
        idx = [i for i, r in enumerate(regime) if r == name]
        if idx:
            ax.errorbar([freq[i] for i in idx], [omega[i] for i in idx], yerr=[err[i] for i in idx], fmt="o", ms=3,
                        capsize=2, color=colour, label=name)
    f1_theory = math.sqrt(9.81 / (amplitude_mm * 1e-3)) / (2 * math.pi)
    ax.axvline(f1_theory, color="0.4", ls="--", lw=0.8, label=r"$\sqrt{g/A}/2\pi$")
    f1 = (run.get("transitions") or {}).get("f1_hz")
    if f1:
        ax.axvspan(f1 - (run["transitions"].get("f1_err_hz") or 0), f1 + (run["transitions"].get("f1_err_hz") or 0),
                   color="tab:orange", alpha=0.3, label=f"f1 = {f1:.1f} Hz")
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel(r"$\omega$ [rad/s]")
    ax.set_title(f"{run.get('material', '')}, A = {amplitude_mm:g} mm", fontsize=8)
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
