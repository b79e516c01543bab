#!/usr/bin/python3
"""Writes the Welch golden file for rheovane's analysis tests.

Run with Debian's scipy (python3-scipy) from the repository root or anywhere:
    /usr/bin/python3 tests/analysis/golden/make_golden.py
It writes welch_cases.json next to this script: for each case the input, the parameters (named
as in scipy.signal.welch) and scipy's output, plus the tolerance the C++ test applies:
|P_cpp - P_scipy| <= rtol * |P_scipy| + atol_rel_max * max(P_scipy). Floats are written with
repr(), so they round-trip exactly.
"""
import json
import os
import sys
import warnings

import numpy as np
import scipy
import scipy.signal as sig

RTOL = 1e-10
ATOL_REL_MAX = 1e-13  # only bins ~13 orders below the peak (e.g. a detrended DC bin) use it


INPUTS = {}


def case(name, x, fs, window, nperseg, noverlap, detrend, scaling, note=""):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "nperseg > input length" is expected for some cases
        f, p = sig.welch(x, fs=fs, window=window, nperseg=nperseg, noverlap=noverlap,
                         detrend=detrend, scaling=scaling)
    key = None
    for k, v in INPUTS.items():
        if v.shape == x.shape and np.array_equal(v, x):
            key = k
    if key is None:
        key = f"in{len(INPUTS)}"
        INPUTS[key] = np.array(x, dtype=float)
    return {
        "name": name,
        "input": key,
        "note": note,
        "fs": fs,
        "window": window,
        "nperseg": nperseg,
        "noverlap": noverlap,  # null: scipy's default nperseg // 2
        "detrend": detrend if detrend else "none",
        "scaling": scaling,
        "f": [float(v) for v in f],
        "p": [float(v) for v in p],
    }


def main():
    rng = np.random.default_rng(20261212)
    cases = []

    fs = 1000.0
    t = np.arange(2048) / fs
    # Vibrating-bed surrogate: Delta Z in mm, a 37 Hz drive, its f/2, noise.
    dz = 0.8 * np.sin(2 * np.pi * 37.0 * t) + 0.05 * np.sin(2 * np.pi * 18.5 * t) + 0.01 * rng.standard_normal(t.size)
    cases.append(case("hann_default", dz, fs, "hann", 256, None, "constant", "density",
                      "scipy defaults apart from nperseg; mm^2/Hz"))
    drift = dz + 3.0 + 0.4 * t
    cases.append(case("hann_dc_drift_linear", drift, fs, "hann", 512, None, "linear", "density",
                      "DC offset and linear drift removed per segment"))
    cases.append(case("hann_dc_drift_constant", drift, fs, "hann", 512, None, "constant", "density"))
    cases.append(case("hann_no_detrend", dz + 1.5, fs, "hann", 256, 64, False, "density"))

    x = rng.standard_normal(1501) + 0.3 * np.cos(2 * np.pi * 0.123 * np.arange(1501))
    cases.append(case("hamming_spectrum_odd_len", x, 250.0, "hamming", 100, 25, "linear", "spectrum",
                      "odd input length, even nperseg"))
    cases.append(case("blackman_odd_nperseg", x, 2.0, "blackman", 127, 0, False, "density", "odd nperseg, no overlap"))
    cases.append(case("boxcar_max_overlap", x[:700], 10.0, "boxcar", 64, 63, "constant", "spectrum",
                      "noverlap = nperseg - 1"))
    cases.append(case("hann_odd_nperseg_linear", x[:1001], 50.0, "hann", 201, 150, "linear", "density"))
    cases.append(case("hamming_big_overlap", x, 1.0, "hamming", 256, 200, "constant", "density"))

    tone = np.sin(2 * np.pi * 16.0 * np.arange(512) / 256.0)  # exactly on bin 16 with nperseg 256
    cases.append(case("tone_on_bin_boxcar", tone, 256.0, "boxcar", 256, 0, False, "spectrum"))
    tone2 = np.sin(2 * np.pi * 16.5 * np.arange(512) / 256.0)
    cases.append(case("tone_between_bins_hann", tone2, 256.0, "hann", 256, None, "constant", "spectrum"))

    short = rng.standard_normal(50)
    cases.append(case("shorter_than_nperseg", short, 100.0, "hann", 256, None, "constant", "density",
                      "nperseg falls to the input length (50), noverlap to 25"))
    cases.append(case("shorter_than_nperseg_odd", short[:37], 100.0, "blackman", 64, None, "linear", "density"))
    cases.append(case("single_sample", np.array([2.5]), 1.0, "hann", 256, None, "constant", "density"))
    cases.append(case("two_samples_no_detrend", np.array([1.0, -2.0]), 4.0, "hann", 8, None, False, "spectrum"))

    out = {
        "generator": "tests/analysis/golden/make_golden.py",
        "scipy_version": scipy.__version__,
        "numpy_version": np.__version__,
        "python_version": sys.version.split()[0],
        "tolerance": {"rtol": RTOL, "atol_rel_max": ATOL_REL_MAX},
        "inputs": {k: [float(v) for v in a] for k, a in INPUTS.items()},
        "cases": cases,
    }
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "welch_cases.json")
    with open(path, "w") as fh:
        json.dump(out, fh, indent=None, separators=(",", ":"))
        fh.write("\n")
    print(f"wrote {path}: {len(cases)} cases, scipy {scipy.__version__}")


if __name__ == "__main__":
    main()
