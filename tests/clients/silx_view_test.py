#!/usr/bin/env python3
"""The files people open elsewhere: silx (python3-silx, Debian) opens a run file of the emulated
rig and, by default, draws omega against f with its error bars and labelled axes, as `silx view`
does (its DataViewerFrame picks the view from the NeXus default NXdata). Saves what it drew as
silx-run.png in the working directory. Talks to 127.0.0.1 only; Qt runs offscreen."""
import argparse
import os
import sys
import tempfile
import unittest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
from rheovane_testlib import EmulatedDaemon  # noqa: E402

ARGS = None


class SilxOpensARunFile(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        sys.path.insert(0, os.path.join(ARGS.source_dir, "clients", "python"))
        import rheovane_client as rc
        cls.tmp = tempfile.TemporaryDirectory(prefix="rheovane-silx-")
        scene = os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")
        daemon = EmulatedDaemon(ARGS.daemon, scene, os.path.join(cls.tmp.name, "runs"))
        try:
            cls.swept = rc.Client(daemon.url).sweep(amplitude_mm=0.026, freq="60:300:40", dwell_s=0.5, settle_s=0.2)
        finally:
            assert daemon.stop() == 0

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_the_default_plot_is_omega_against_f_with_its_errors(self):
        import silx.io
        from silx.io import nxdata
        with silx.io.open(self.swept["file"]) as h5:
            default = nxdata.get_default(h5)
            self.assertIsNotNone(default, "silx finds no default NXdata in the run file")
            self.assertTrue(default.is_valid, default.issues)
            self.assertTrue(default.is_curve)
            self.assertEqual(default.signal.name, "/entry/data/omega")
            self.assertEqual(default.axes_dataset_names, ["frequency"])
            self.assertIsNotNone(default.errors, "omega_errors is not seen as the signal's errors")
            self.assertEqual(len(default.errors), len(self.swept["points"]))
            self.assertIn("rad/s", default.signal.attrs["long_name"])
            self.assertIn("Hz", h5["/entry/data/frequency"].attrs["long_name"])

    def test_silx_view_draws_that_curve_with_error_bars(self):
        from silx.gui import qt
        from silx.gui.data.DataViewerFrame import DataViewerFrame
        from silx.gui.plot import PlotWidget
        import silx.io
        app = qt.QApplication.instance() or qt.QApplication([])
        with silx.io.open(self.swept["file"]) as h5:
            frame = DataViewerFrame()
            frame.resize(800, 600)
            frame.setData(h5["/entry"])
            frame.show()
            app.processEvents()
            self.assertEqual(type(frame.displayedView()).__name__, "_NXdataView")
            curves = [c for p in frame.findChildren(PlotWidget) for c in p.getAllCurves()]
            self.assertEqual(len(curves), 1)
            x, y, _, yerr = curves[0].getData()
            self.assertEqual(list(x), [p["frequency_hz"] for p in self.swept["points"]])
            self.assertIsNotNone(yerr)
            self.assertEqual(len(yerr), len(x))
            plot = next(p for p in frame.findChildren(PlotWidget) if p.getAllCurves())
            for _ in range(20):  # the view's stacked widget shows its curve page after a few events
                app.processEvents()
            self.assertTrue(plot.isVisible(), "the curve's plot is not the one on screen")
            self.assertIn("Hz", plot.getXAxis().getLabel())
            self.assertIn("rad/s", plot.getYAxis().getLabel())
            self.assertTrue(frame.grab().save("silx-run.png"))
            frame.close()


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--daemon", required=True)
    ap.add_argument("--source-dir", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
