#!/usr/bin/python3
"""The dashboard in a real browser: headless Chromium (Debian's chromium + chromium-driver,
driven by python3-selenium) against rheovaned on a paced (real-time) surrogate rig.

It checks what a technician relies on: the page loads with no console errors and no token left in
the address bar; during a sweep the omega(f) chart gains points, the live omega updates and the
theta(t) and Delta Z(t) charts grow; a bad value in the form shows the daemon's own message next to
its field (for sweep.start and queue.add alike); a sweep started from the form runs; abort stops
one; a stored run opens (and overlays a second) and its HDF5 file and CSV download; a plan added
from the page appears in the queue, the queue started from the page runs it and its run opens, an
operator step waits with its message until Continue; an observer token sees no operator control. Screenshots of the page and each panel go to --artifacts (and with --docs-images to
docs/images/dashboard-*.png). Every wait has a deadline; a missing browser fails, naming the fix.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
from rheovane_testlib import EmulatedDaemon, local_token  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
# Short points so a whole sweep fits the test's budget; the rig runs in real time (pace = 1).
SWEEP_FREQ = "80:200:40"  # 80, 120, 160, 200 Hz around steel's f1 (98 Hz at 0.026 mm)


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def wait_for(what, predicate, timeout_s=20.0, interval_s=0.1):
    """Polls `predicate` until it returns a truthy value; fails naming `what` after the deadline."""
    deadline = time.monotonic() + timeout_s
    last_error = None
    while time.monotonic() < deadline:
        try:
            value = predicate()
            if value:
                return value
        except Exception as e:  # a stale element while the page redraws: try again
            last_error = e
        time.sleep(interval_s)
    raise Failure(f"timed out after {timeout_s:.0f} s waiting for {what}" + (f" (last error: {last_error})" if last_error else ""))


def start_browser(download_dir):
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.path.exists(p)]
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        missing.append("python3-selenium")
    if missing:
        raise Failure("the browser test needs " + ", ".join(missing) +
                      ": run scripts/install-deps.sh (Debian packages chromium, chromium-driver, python3-selenium)")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1400,1900", "--hide-scrollbars", "--disable-extensions"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    options.add_experimental_option("prefs", {"download.default_directory": download_dir,
                                              "download.prompt_for_download": False})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(30)
    driver.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": download_dir})
    return driver


def rpc(url, token, method, params=None):
    body = json.dumps({"jsonrpc": "2.0", "id": 1, "method": method, "params": params or {}}).encode()
    request = urllib.request.Request(url + "/rpc", body, {"Content-Type": "application/json",
                                                          "Authorization": "Bearer " + token})
    with urllib.request.urlopen(request, timeout=10) as reply:
        return json.loads(reply.read())


def fetch(url, token=None):
    headers = {"Authorization": "Bearer " + token} if token else {}
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=10) as reply:
            return reply.status, reply.headers, reply.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers, e.read()


class DashboardTest:
    def __init__(self, args):
        self.args = args
        self.tmp = tempfile.TemporaryDirectory(prefix="rheovane-browser-")
        self.downloads = os.path.join(self.tmp.name, "downloads")
        os.makedirs(self.downloads)
        os.makedirs(args.artifacts, exist_ok=True)
        scene = os.path.join(self.tmp.name, "paced.toml")
        with open(scene, "w") as f:
            f.write("[scene]\nname = 'paced-steel'\nmodel = 'surrogate'\npace = 1.0\n[material]\nname = 'steel'\n")
        # An observer's token in the daemon's tokens file ($XDG_CONFIG_HOME/rheovane/tokens).
        config = os.path.join(self.tmp.name, "config")
        os.makedirs(os.path.join(config, "rheovane"), mode=0o700)
        made = subprocess.run([args.daemon, "token", "add", "student", "--role", "observer", "--tokens",
                               os.path.join(config, "rheovane", "tokens")], capture_output=True, text=True, timeout=30)
        check(made.returncode == 0, f"rheovaned token add: {made.stderr.strip()}")
        self.observer_token = made.stdout.strip().splitlines()[-1]
        os.environ["XDG_CONFIG_HOME"] = config
        self.daemon = EmulatedDaemon(args.daemon, scene, os.path.join(self.tmp.name, "runs"))
        self.url = self.daemon.url
        self.token = local_token(self.url)
        self.driver = None

    # --- helpers on the page ---
    def q(self, css):
        from selenium.webdriver.common.by import By
        return self.driver.find_element(By.CSS_SELECTOR, css)

    def qs(self, css):
        from selenium.webdriver.common.by import By
        return self.driver.find_elements(By.CSS_SELECTOR, css)

    def text(self, css):
        return self.q(css).text.strip()

    def fill(self, field, value):
        e = self.q("#" + field)
        e.clear()
        e.send_keys(value)

    def console_errors(self):
        return [e for e in self.driver.get_log("browser") if e.get("level") == "SEVERE"]

    def shot(self, name, css=None):
        target = os.path.join(self.args.artifacts, f"dashboard-{name}.png")
        if css:
            self.driver.execute_script("arguments[0].scrollIntoView()", self.q(css))
            self.q(css).screenshot(target)
        else:
            self.driver.save_screenshot(target)
        if self.args.docs_images:
            shutil.copy(target, os.path.join(self.args.source_dir, "docs", "images", f"dashboard-{name}.png"))

    def start_sweep_from_form(self, freq, dwell, settle):
        self.fill("freq", freq)
        self.fill("dwell", dwell)
        self.fill("settle", settle)
        self.q("#btn-start").click()
        return wait_for("the form to say the sweep started",
                        lambda: "started run-" in self.text("#form-message") and self.text("#form-message"))

    def row_button(self, run_id, css):
        """Clicks `css` in the run's row, finding the row again on every try: the list is redrawn
        whenever a sweep ends or a filter changes."""
        def click():
            for row in self.qs("#runs-table tr"):
                if row.get_attribute("data-run") == run_id:
                    row.find_element("css selector", css).click()
                    return True
            return False
        wait_for(f"{css} of run {run_id}", click, 10)

    def single_row_id(self):
        """The run id of the list's only row, else None (read in one go: the list may be redrawn)."""
        return self.driver.execute_script(
            "const rows = document.querySelectorAll('#runs-table tr');"
            "return rows.length === 1 ? rows[0].dataset.run : null;")

    def set_state_filter(self, value):
        self.driver.execute_script("const f = document.getElementById('filter-state'); f.value = arguments[0];"
                                   "f.dispatchEvent(new Event('input'))", value)

    def sweep_points(self):
        return int(self.q("#chart-sweep").get_attribute("data-points") or 0)

    # --- the checks ---
    def test_token_is_asked_for_then_taken_from_the_url(self):
        self.driver.get(self.url + "/")
        wait_for("the token box on a page opened without one", lambda: self.q("#auth").is_displayed())
        self.driver.get_log("browser")  # the 401s of that tokenless page are expected: not counted
        self.driver.get(f"{self.url}/?token={self.token}")
        wait_for("the live connection", lambda: self.text("#connection") == "live", 30)
        check("token" not in self.driver.current_url, f"the token stayed in the address bar: {self.driver.current_url}")
        stored = self.driver.execute_script("return sessionStorage.getItem('rheovane.token')")
        check(stored == self.token, "the token is not in sessionStorage")
        check(self.driver.execute_script("return localStorage.length") == 0, "the page wrote to localStorage")
        wait_for("the rig panel's state", lambda: self.text("#rig-state") == "idle")
        check("V =" in self.text("#rig-motor") and "f =" in self.text("#rig-shaker"), "rig readbacks missing")
        check(len(self.qs("#rig-instruments tr")) == 4, "the four instruments are not listed")
        check(len(self.qs("#rig-interlocks li")) >= 5, "the interlocks are not listed")

    def test_bad_value_shows_the_daemons_message_at_its_field(self):
        bad = {"amplitude_mm": 0.026, "start_hz": 100, "stop_hz": 5000, "step_hz": 1000, "dwell_s": 1}
        reply = rpc(self.url, self.token, "sweep.start", bad)
        check("error" in reply and reply["error"]["code"] == -32602, f"the daemon accepted {bad}: {reply}")
        expected = reply["error"]["message"]
        self.fill("freq", "100:5000:1000")
        self.q("#btn-start").click()
        shown = wait_for("the daemon's message next to the frequencies",
                         lambda: self.text('.field-error[data-for="freq"]'))
        check(shown == expected, f"the field shows {shown!r}, the daemon said {expected!r}")
        check(self.text('.field-error[data-for="amplitude"]') == "", "the message went to the wrong field")
        self.shot("controls-error", "#panel-controls")

    def signal_points(self):
        return [int(self.q(f"#chart-{c}").get_attribute("data-points") or 0) for c in ("theta", "dz")]

    def test_sweep_from_the_form_draws_live(self):
        before = self.signal_points()
        self.start_sweep_from_form(SWEEP_FREQ, "1", "0.3")
        check(self.text('.field-error[data-for="freq"]') == "", "the old error stayed after a good start")
        omegas = set()
        frames = []

        def live_and_growing():
            value = self.text("#live-omega-value")
            if value not in ("", "–"):
                omegas.add(value)
            frames.append(int(self.q("#chart-omega").get_attribute("data-frames") or 0))
            return len(omegas) >= 3 and self.sweep_points() >= 2

        wait_for("the live omega to change and the omega(f) chart to gain points", live_and_growing, 40)
        check(max(frames) > 5, f"the omega(t) chart holds only {max(frames)} frames")
        during = self.signal_points()
        # 10 bins a frame, 10 frames a second: a second of sweep adds about 100 to each.
        check(all(d >= b + 100 for b, d in zip(before, during)) or all(d >= 6000 for d in during),
              f"theta(t) and Delta Z(t) did not grow during the sweep: {before} -> {during}")
        envelope = self.driver.execute_script(
            "const u = document.querySelector('#chart-dz'); return u.dataset.points > 0 && window.rheovaneSignals();")
        check(envelope and envelope["dz_span_mm"] > 0.01,
              f"Delta Z(t) shows no oscillation while the shaker runs: {envelope}")
        growth = [self.sweep_points()]
        wait_for("all four points", lambda: growth.append(self.sweep_points()) or growth[-1] >= 4, 40)
        check(growth == sorted(growth), f"the point count went down: {growth}")
        wait_for("the sweep to end", lambda: "(complete)" in self.text("#sweep-run"), 20)
        check(self.text("#sweep-progress-text").startswith("4 / 4"), "progress is not 4 / 4")
        check(self.text("#sweep-theory").endswith("Hz"), "the theory f1 is not shown")
        check("Welch segment" in self.text("#spectrum-caption"), "no spectrum was drawn")
        self.shot("page")
        for panel in ("rig", "live", "sweep", "controls"):
            self.shot(panel, f"#panel-{panel}")

    def test_abort_from_the_page(self):
        self.start_sweep_from_form("80:400:20", "1", "0.2")
        wait_for("the rig to run", lambda: self.text("#rig-state") == "running", 20)
        wait_for("the abort button to be enabled", lambda: self.q("#btn-abort").is_enabled(), 10)
        self.q("#btn-abort").click()
        wait_for("the sweep to end as aborted", lambda: "(aborted)" in self.text("#sweep-run"), 20)
        wait_for("the rig to be idle", lambda: self.text("#rig-state") == "idle", 20)
        status = rpc(self.url, self.token, "rig.status")["result"]
        check(not status["shaker"]["output_on"] and not status["motor"]["output_on"], "shaker or motor left on")

    def test_runs_open_overlay_and_download(self):
        self.q("#runs-refresh").click()
        wait_for("two runs in the list", lambda: len(self.qs("#runs-table tr")) >= 2)
        self.set_state_filter("complete")
        complete_id = wait_for("the complete run alone", self.single_row_id)
        self.set_state_filter("aborted")
        aborted_id = wait_for("the aborted run alone", self.single_row_id)
        self.set_state_filter("")
        wait_for("the filter cleared", lambda: len(self.qs("#runs-table tr")) >= 2)
        self.row_button(complete_id, "button.link")
        wait_for("the opened run's curve", lambda: self.q("#runs-chart").get_attribute("data-runs") == "1"
                 and self.qs("#runs-chart canvas"))
        self.row_button(aborted_id, "button.link")
        wait_for("two runs overlaid", lambda: self.q("#runs-chart").get_attribute("data-runs") == "2")
        check(len(self.qs("#runs-transitions tr")) == 2, "the transitions of the two runs are not listed")
        self.row_button(complete_id, 'button[data-kind="h5"]')
        saved = os.path.join(self.downloads, complete_id + ".h5")
        wait_for("the HDF5 download", lambda: os.path.exists(saved) and os.path.getsize(saved) > 0, 20)
        with open(saved, "rb") as f:
            check(f.read(8) == HDF5_MAGIC, "the downloaded file is not HDF5")
        self.row_button(complete_id, 'button[data-kind="csv"]')
        saved_csv = os.path.join(self.downloads, complete_id + ".csv")
        wait_for("the CSV download", lambda: os.path.exists(saved_csv) and os.path.getsize(saved_csv) > 0, 20)
        self.shot("runs", "#panel-runs")
        # The same URLs as a script fetches them: the token is needed, and the bytes are the file's.
        status, headers, body = fetch(f"{self.url}/runs/{complete_id}.h5", self.token)
        check(status == 200 and body[:8] == HDF5_MAGIC, f"GET /runs/{complete_id}.h5: {status}")
        status, headers, body = fetch(f"{self.url}/runs/{complete_id}.csv", self.token)
        lines = body.decode().splitlines()
        check(status == 200 and lines[0].startswith("index,frequency_hz,omega_rad_s,omega_err_rad_s"), "CSV header")
        check(len(lines) == 5, f"the CSV has {len(lines) - 1} points, not 4")
        status, _, _ = fetch(f"{self.url}/runs/{complete_id}.h5")
        check(status == 401, f"a download without a token got {status}")

    # --- the plan queue ---
    def queue_rows(self, table):
        return self.driver.execute_script(
            "return [...document.querySelectorAll(arguments[0] + ' tr')].map(r => [r.dataset.item, r.innerText]);",
            f"#queue-{table}")

    def test_queue_refuses_a_bad_value_at_its_field(self):
        bad = {"kind": "sweep", "params": {"amplitude_mm": 0.026, "start_hz": 100, "stop_hz": 5000, "step_hz": 1000,
                                           "dwell_s": 1, "repeats": 1, "motor_voltage_v": 3}}
        reply = rpc(self.url, self.token, "queue.add", {"plan": bad})
        check("error" in reply and reply["error"]["code"] == -32602, f"queue.add accepted {bad}: {reply}")
        expected = reply["error"]["message"]
        self.fill("freq", "100:5000:1000")
        self.fill("dwell", "1")
        self.fill("settle", "")
        self.q("#btn-queue-add").click()
        shown = wait_for("queue.add's message next to the frequencies", lambda: self.text('.field-error[data-for="freq"]'))
        check(shown == expected, f"the field shows {shown!r}, the daemon said {expected!r}")
        check(self.queue_rows("pending") == [], "a refused plan is in the queue")

    def test_queue_add_start_and_continue_from_the_page(self):
        self.fill("freq", SWEEP_FREQ)
        self.fill("dwell", "0.5")
        self.fill("settle", "0.2")
        self.q("#btn-queue-add").click()
        wait_for("the form to say the plan was queued", lambda: "queued q-" in self.text("#form-message"))
        check(self.text('.field-error[data-for="freq"]') == "", "the old error stayed after a good plan")
        self.fill("queue-operator-text", "load glass beads, then continue")
        self.q("#btn-queue-operator").click()
        rows = wait_for("both plans listed in order", lambda: (lambda r: len(r) == 2 and r)(self.queue_rows("pending")))
        sweep_id, step_id = rows[0][0], rows[1][0]
        check("A = 0.026 mm" in rows[0][1] and "80:200:40 Hz" in rows[0][1], f"the sweep's summary: {rows[0][1]!r}")
        check("load glass beads" in rows[1][1] and "local-operator" in rows[1][1], f"the step's row: {rows[1][1]!r}")
        check("of rig time" in self.text("#queue-estimate"), "no total time shown")
        self.shot("queue-pending", "#panel-queue")
        self.q("#btn-queue-start").click()
        wait_for("the queue's sweep to run", lambda: self.text("#queue-state") == "running" and sweep_id in self.text("#queue-current"), 20)
        wait_for("the operator step to wait with its message", lambda: self.q("#queue-waiting").is_displayed()
                 and "load glass beads" in self.text("#queue-waiting-message"), 60)
        self.shot("queue-waiting", "#panel-queue")
        history = self.queue_rows("history")
        check(history and history[0][0] == sweep_id and "complete" in history[0][1], f"the sweep's history row: {history}")
        run_id = self.driver.execute_script(
            "const b = document.querySelector('#queue-history tr[data-item=\"' + arguments[0] + '\"] button.run-link');"
            "return b ? b.dataset.run : null;", sweep_id)
        check(run_id and run_id.startswith("run-"), f"the sweep's run is not shown in the history: {history}")
        self.q("#btn-queue-continue").click()
        wait_for("the step to complete and the queue to stop", lambda: self.text("#queue-state") == "stopped"
                 and not self.q("#queue-waiting").is_displayed()
                 and (lambda h: h and h[0][0] == step_id and "complete" in h[0][1])(self.queue_rows("history")), 20)
        opened = int(self.q("#runs-chart").get_attribute("data-runs") or 0)
        self.q(f'#queue-history button.run-link[data-run="{run_id}"]').click()
        short = run_id.split("-", 2)[-1]  # the overlay's chips name a run without its date
        wait_for("the queue's run opened in the runs panel", lambda: int(self.q("#runs-chart").get_attribute("data-runs") or 0) == opened + 1
                 and short in self.text("#runs-opened"))
        self.shot("queue", "#panel-queue")

    def test_an_observer_sees_no_operator_controls(self):
        self.driver.get(f"{self.url}/?token={self.observer_token}")
        wait_for("the live connection as an observer", lambda: self.text("#connection") == "live", 30)
        wait_for("the observer's note", lambda: self.q("#observer-note").is_displayed())
        wait_for("the queue's history", lambda: len(self.queue_rows("history")) >= 2)
        visible = [b.get_attribute("id") or b.text for b in self.qs("#panel-controls button, #panel-queue button")
                   if b.is_displayed() and "run-link" not in (b.get_attribute("class") or "")]
        check(visible == [], f"an observer sees operator controls: {visible}")
        check(self.text("#rig-state") != "–", "the observer does not see the rig")
        self.shot("queue-observer", "#panel-queue")

    def test_static_files_as_served(self):
        status, headers, body = fetch(self.url + "/lib/uPlot.esm.js")
        check(status == 200 and headers["Content-Type"].startswith("text/javascript"), "the library is not served")
        check(headers.get("ETag"), "the library has no ETag")
        status, _, _ = fetch(self.url + "/%2e%2e/%2e%2e/etc/passwd")
        check(status == 400, f"a traversal got {status}")
        request = urllib.request.Request(self.url + "/", headers={"Accept": "text/plain"})
        with urllib.request.urlopen(request, timeout=10) as reply:
            check(b"POST /rpc" in reply.read(), "Accept: text/plain does not get the text page")

    def run(self):
        tests = [self.test_static_files_as_served, self.test_token_is_asked_for_then_taken_from_the_url,
                 self.test_bad_value_shows_the_daemons_message_at_its_field, self.test_sweep_from_the_form_draws_live,
                 self.test_abort_from_the_page, self.test_runs_open_overlay_and_download,
                 self.test_queue_refuses_a_bad_value_at_its_field, self.test_queue_add_start_and_continue_from_the_page,
                 self.test_an_observer_sees_no_operator_controls]
        passed = failed = 0
        try:
            self.driver = start_browser(self.downloads)
            for test in tests:
                started = time.monotonic()
                try:
                    test()
                    errors = self.console_errors()
                    check(not errors, "console errors: " + "; ".join(e["message"] for e in errors))
                    passed += 1
                    print(f"PASS {test.__name__} ({time.monotonic() - started:.1f} s)", flush=True)
                except Exception as e:
                    failed += 1
                    detail = "\n    ".join(str(e).splitlines()[:3])  # selenium appends a native stack trace
                    print(f"FAIL {test.__name__}: {type(e).__name__}: {detail}", flush=True)
                    if self.driver:
                        self.driver.save_screenshot(os.path.join(self.args.artifacts, f"failed-{test.__name__}.png"))
                    if test in tests[:2]:
                        break  # the rest need the page and its token
        finally:
            if self.driver:
                self.driver.quit()
            self.daemon.stop()
            self.tmp.cleanup()
        print(f"{passed} passed, {failed} failed")
        return 0 if failed == 0 and passed == len(tests) else 1


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--daemon", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--artifacts", required=True, help="where the screenshots go")
    parser.add_argument("--docs-images", action="store_true", help="also copy them to docs/images/")
    args = parser.parse_args()
    try:
        return DashboardTest(args).run()
    except Failure as e:
        print(f"FAIL: {e}")
        return 1


if __name__ == "__main__":
    sys.exit(main())
