#!/usr/bin/env python3
"""The CLI as a new user meets it (issue 15 item 7), against rheovaned on the emulated steel rig:
the material the rig holds is said and another refused, ranges sweep downwards and say where
they end, stalled points print as stalled, errors come as JSON under --json, an unknown command
names the commands, a server that is not rheovaned is named as such, `watch --until-finished`
with no sweep says what it waits for, `plot` draws runs and points. Talks to 127.0.0.1 only.
"""
import argparse
import http.server
import json
import os
import subprocess
import sys
import tempfile
import threading
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import EmulatedDaemon  # noqa: E402

ARGS = None




class NotRheovaned(http.server.BaseHTTPRequestHandler):
    def do_POST(self):
        body = b"<!DOCTYPE html><html><head><title>Printer setup</title></head><body>hello</body></html>"
        self.send_response(200)
        self.send_header("Content-Type", "text/html")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


class CliAsANewUser(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="rheovane-cli-")
        scene = os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")
        cls.daemon = EmulatedDaemon(ARGS.daemon, scene, os.path.join(cls.tmp.name, "runs"))

    @classmethod
    def tearDownClass(cls):
        rc = cls.daemon.stop()
        cls.tmp.cleanup()
        assert rc == 0, f"daemon exited with {rc} on SIGTERM"

    def cli(self, *args, url=None):
        return subprocess.run([ARGS.cli, "--url", url or self.daemon.url, *args], capture_output=True, text=True,
                              timeout=120)

    def test_another_material_than_the_rigs_is_refused_and_the_rigs_is_said(self):
        r = self.cli("sweep", "--material", "glass", "--amplitude-mm", "0.026", "--freq", "100,120", "--dwell", "0.3")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("the emulated rig holds steel", r.stderr)
        r = self.cli("sweep", "--amplitude-mm", "0.026", "--freq", "100,120", "--dwell", "0.3", "--settle", "0.1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("material steel (the emulated rig's", r.stderr)

    def test_a_range_sweeps_downwards_and_says_where_it_ends(self):
        r = self.cli("--json", "sweep", "--amplitude-mm", "0.026", "--freq", "160:100:20", "--dwell", "0.3",
                     "--settle", "0.1")
        self.assertEqual(r.returncode, 0, r.stderr)
        f = [p["frequency_hz"] for p in json.loads(r.stdout)["points"]]
        self.assertEqual(f, [160, 140, 120, 100])
        r = self.cli("sweep", "--amplitude-mm", "0.026", "--freq", "100:135:10", "--dwell", "0.3", "--settle", "0.1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("stop 135 Hz is not on the 10 Hz grid from 100 Hz: the last point is 130 Hz", r.stderr)

    def test_a_stalled_point_prints_as_stalled_not_as_zero_plus_minus_zero(self):
        # Far below f1 (97.8 Hz), after a settle long enough for a vane still turning from an
        # earlier test's sweep to come to rest: its encoder count stops changing.
        r = self.cli("sweep", "--amplitude-mm", "0.026", "--freq", "30,35,40", "--dwell", "1", "--settle", "3")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("0.00000      0.00000", r.stdout)
        self.assertIn("stalled", r.stdout, r.stdout)

    def test_errors_under_json_are_json(self):
        r = self.cli("--json", "show", "run-that-does-not-exist")
        self.assertEqual(r.returncode, 4, r.stderr)
        e = json.loads(r.stdout)["error"]
        self.assertEqual(e["exit_code"], 4)
        self.assertEqual(e["rpc_code"], -32001)
        self.assertIn("run-that-does-not-exist", e["message"])

    def test_an_unknown_command_names_the_commands(self):
        r = self.cli("sweeep")
        self.assertEqual(r.returncode, 2)
        self.assertIn("unknown command 'sweeep'", r.stderr)
        self.assertIn("sweep, status", r.stderr)

    def test_a_server_that_is_not_rheovaned_is_named_as_such(self):
        server = http.server.HTTPServer(("127.0.0.1", 0), NotRheovaned)
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        try:
            r = self.cli("--token", "x", "status", url=f"http://127.0.0.1:{server.server_port}")
        finally:
            server.shutdown()
        self.assertEqual(r.returncode, 4, r.stderr)
        self.assertIn("an HTML page titled 'Printer setup'", r.stderr)
        self.assertIn("not rheovaned", r.stderr)
        self.assertNotIn("<body>", r.stderr)

    def test_watch_until_finished_with_no_sweep_says_what_it_waits_for(self):
        r = self.cli("watch", "--until-finished", "--duration", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("no sweep is running", r.stderr)
        self.assertIn("waiting for the next one to start and finish", r.stderr)

    def test_plot_draws_a_run_its_points_and_an_overlay(self):
        runs = []
        for a_mm in ("0.026", "0.053"):
            r = self.cli("--json", "sweep", "--amplitude-mm", a_mm, "--freq", "50:300:25", "--dwell", "0.5", "--settle", "0.1")
            self.assertEqual(r.returncode, 0, r.stderr)
            runs.append(json.loads(r.stdout))
        out = self.tmp.name
        magic = {".png": b"\x89PNG", ".svg": b"<?xml", ".pdf": b"%PDF"}
        cases = [([runs[0]["file"]], [], "sweep.png"), ([runs[0]["id"]], [], "by-id.svg"),
                 ([runs[0]["file"], runs[1]["file"]], [], "overlay.pdf"),
                 ([runs[0]["file"]], ["--what", "spectrum", "--point", "4"], "spectrum.png"),
                 ([runs[0]["file"]], ["--what", "theta", "--point", "6"], "theta.png"),
                 ([runs[0]["file"]], ["--what", "dz"], "dz.svg")]
        for files, extra, name in cases:
            path = os.path.join(out, name)
            r = self.cli("plot", *files, *extra, "-o", path)
            self.assertEqual(r.returncode, 0, f"{name}: {r.stderr}")
            with open(path, "rb") as f:
                head = f.read(8)
            self.assertTrue(head.startswith(magic[os.path.splitext(name)[1]]), f"{name}: {head!r}")
            self.assertGreater(os.path.getsize(path), 5000, name)
        r = self.cli("plot", runs[0]["file"], "-o", os.path.join(out, "figure.jpg"))
        self.assertEqual(r.returncode, 2)
        self.assertIn(".png, .svg or .pdf", r.stderr)
        r = self.cli("plot", runs[0]["file"], "--what", "spectrum", "--point", "99", "-o", os.path.join(out, "x.png"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("no point 99", r.stderr)

    def test_the_run_file_keeps_the_scenes_text_and_sub_second_times(self):
        import h5py
        r = self.cli("--json", "sweep", "--amplitude-mm", "0.026", "--freq", "100", "--dwell", "0.3", "--settle", "0.1")
        self.assertEqual(r.returncode, 0, r.stderr)
        run = json.loads(r.stdout)
        with open(os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml")) as f:
            scene = f.read()
        self.assertEqual(run.get("scene_text"), scene)
        with h5py.File(run["file"]) as h:
            self.assertEqual(h["entry/instrument/scene_text"][()].decode(), scene)
        self.assertRegex(run["start_time"], r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z$")

    def test_help_shows_the_defaults(self):
        r = self.cli("sweep", "--help")
        self.assertEqual(r.returncode, 0)
        self.assertIn("--dwell FLOAT=2", r.stdout)


def main():
    global ARGS
    p = argparse.ArgumentParser()
    p.add_argument("--daemon", required=True)
    p.add_argument("--cli", required=True)
    p.add_argument("--source-dir", required=True)
    ARGS, rest = p.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])


if __name__ == "__main__":
    main()
