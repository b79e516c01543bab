#!/usr/bin/env python3
"""rheovane-sim --out writes NeXus that a viewer opens on its own: /entry (NXentry) with the
scene's text, /entry/data (NXdata) with every observable in its `units` against time and a
default signal; and the tool exits 0. With the CLI given, `rheovane plot` draws the file (probe
velocity, top plate, energies). Usage: sim_output_nexus_test.py RHEOVANE_SIM SCENE [RHEOVANE]"""
import os
import subprocess
import sys
import tempfile

import h5py


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def main():
    sim, scene = sys.argv[1], sys.argv[2]
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "box.h5")
        r = subprocess.run([sim, scene, "--steps", "400", "--no-settle", "--quiet", "--set", "box.grains=100",
                            "--set", "contact.e_g=0.8", "--out", out], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, f"rheovane-sim exited {r.returncode}: {r.stderr}"
        with h5py.File(out) as f:
            assert text(f.attrs["default"]) == "entry"
            entry = f["entry"]
            assert text(entry.attrs["NX_class"]) == "NXentry"
            with open(scene) as s:
                assert text(entry["scene"][()]) == s.read(), "the scene's text is stored, not only its path"
            data = entry[text(entry.attrs["default"])]
            assert text(data.attrs["NX_class"]) == "NXdata"
            signal = text(data.attrs["signal"])
            assert signal == "probe_x", signal
            axes = [text(a) for a in data.attrs["axes"]]
            assert axes == ["time"], axes
            n = data["time"].shape[0]
            assert n == 5, f"{n} samples, expected 5 (400 steps, a sample every 0.05 t0 plus the first)"
            for name, ds in data.items():
                assert "units" in ds.attrs, f"{name} has no 'units' attribute"
                assert "unit" not in ds.attrs, f"{name} still has the non-NeXus 'unit'"
                assert ds.shape == (n,), f"{name}: shape {ds.shape}"
            assert text(data["probe_x"].attrs["units"]) == "d"
            assert text(data["time"].attrs["units"]) == "t0"
            for aux in data.attrs["auxiliary_signals"]:
                assert text(aux) in data, f"auxiliary signal {text(aux)} missing"
        if len(sys.argv) > 3:
            png = os.path.join(tmp, "box.png")
            p = subprocess.run([sys.argv[3], "plot", out, "-o", png], capture_output=True, text=True, timeout=60)
            assert p.returncode == 0, f"rheovane plot exited {p.returncode}: {p.stderr}"
            with open(png, "rb") as f:
                assert f.read(4) == b"\x89PNG", "not a PNG"
            assert os.path.getsize(png) > 20000, os.path.getsize(png)
    print("rheovane-sim output is NeXus: entry/data with units, signal probe_x against time")


if __name__ == "__main__":
    main()
