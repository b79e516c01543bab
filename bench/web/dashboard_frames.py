#!/usr/bin/python3
"""Frame time and CPU of the dashboard in headless Chromium during a sweep at the default live rates.

rheovaned runs a paced (real-time) surrogate rig; the page is opened with the local token and
subscribes as it always does (live.* at 10 Hz, a spectrum per Welch segment, live.signals'
theta and Delta Z bins at 10 frames/s), with the queue panel's queue.list calls. For an idle window
and then a window during a sweep, it reads:
  - the page's own hook (window.rheovaneMetrics, web/js/main.js): requestAnimationFrame deltas,
    redraws, notifications handled; a frame counts as dropped for each 16.7 ms period it overran;
  - Chromium's DevTools Performance metrics (TaskDuration, ScriptDuration, LayoutDuration) over
    the window, i.e. main-thread time of the renderer;
  - CPU time (utime + stime from /proc) of every process of that Chromium (browser, renderer, GPU,
    utility) over the window, as a share of one core.
Usage: bench/web/dashboard_frames.py --daemon build/release/daemon/rheovaned [--seconds 30]
"""
import argparse
import json
import os
import statistics
import sys
import tempfile
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tests"))
from rheovane_testlib import EmulatedDaemon, local_token  # noqa: E402

FRAME_MS = 1000.0 / 60.0
TICKS = os.sysconf("SC_CLK_TCK")


def descendants(pid):
    """pid and every process below it (the chromedriver's Chromium and its children)."""
    children = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            children.setdefault(int(fields[1]), []).append(int(entry))
        except OSError:
            continue
    out, pending = [], [pid]
    while pending:
        p = pending.pop()
        out.append(p)
        pending.extend(children.get(p, []))
    return out


def cpu_seconds(pids):
    total = 0
    for p in pids:
        try:
            with open(f"/proc/{p}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += int(fields[11]) + int(fields[12])  # utime, stime
        except OSError:
            continue
    return total / TICKS


def cdp_metrics(driver):
    return {m["name"]: m["value"] for m in driver.execute_cdp_cmd("Performance.getMetrics", {})["metrics"]}


def measure(driver, root_pid, seconds, sample):
    """One window; with `sample` the page's frame-interval loop runs (it costs a frame every 16.7 ms
    itself), without it the CPU is the dashboard's own."""
    driver.execute_script("const m = window.rheovaneMetrics; m.frameMs.length = 0; m.frames = 0; m.redraws = 0;"
                          "m.messages = 0; m.sample(arguments[0]);", sample)
    pids = descendants(root_pid)
    cpu0, cdp0, t0 = cpu_seconds(pids), cdp_metrics(driver), time.monotonic()
    time.sleep(seconds)
    cpu1, cdp1, t1 = cpu_seconds(descendants(root_pid)), cdp_metrics(driver), time.monotonic()
    m = driver.execute_script("const m = window.rheovaneMetrics; m.sample(false); return {frameMs: m.frameMs,"
                              " frames: m.frames, redraws: m.redraws, messages: m.messages};")
    wall = t1 - t0
    deltas = sorted(m["frameMs"])
    dropped = sum(max(0, round(d / FRAME_MS) - 1) for d in deltas)
    q = lambda p: round(deltas[min(len(deltas) - 1, int(p * len(deltas)))], 1) if deltas else None
    return {
        "wall_s": round(wall, 1), "frames": m["frames"], "fps": round(m["frames"] / wall, 1),
        "frame_ms_p50": q(0.5), "frame_ms_p95": q(0.95), "frame_ms_p99": q(0.99),
        "frame_ms_max": round(deltas[-1], 1) if deltas else None,
        "dropped_frames": dropped, "dropped_pct": round(100.0 * dropped / max(1, dropped + len(deltas)), 2),
        "redraws_per_s": round(m["redraws"] / wall, 1), "notifications_per_s": round(m["messages"] / wall, 1),
        "renderer_main_thread_pct": round(100.0 * (cdp1["TaskDuration"] - cdp0["TaskDuration"]) / wall, 1),
        "script_pct": round(100.0 * (cdp1["ScriptDuration"] - cdp0["ScriptDuration"]) / wall, 1),
        "layout_pct": round(100.0 * (cdp1["LayoutDuration"] - cdp0["LayoutDuration"]) / wall, 2),
        "chromium_cpu_pct_of_core": round(100.0 * (cpu1 - cpu0) / wall, 1),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--daemon", required=True)
    parser.add_argument("--seconds", type=float, default=30.0, help="length of each window")
    args = parser.parse_args()

    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    tmp = tempfile.TemporaryDirectory(prefix="rheovane-web-bench-")
    scene = os.path.join(tmp.name, "paced.toml")
    with open(scene, "w") as f:
        f.write("[scene]\nname = 'paced-steel'\nmodel = 'surrogate'\npace = 1.0\n[material]\nname = 'steel'\n")
    daemon = EmulatedDaemon(args.daemon, scene, os.path.join(tmp.name, "runs"))
    token = local_token(daemon.url)
    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,1900"):
        options.add_argument(arg)
    service = Service("/usr/bin/chromedriver")
    driver = webdriver.Chrome(service=service, options=options)
    try:
        driver.execute_cdp_cmd("Performance.enable", {})
        driver.get(f"{daemon.url}/?token={token}")
        deadline = time.monotonic() + 30
        while driver.execute_script("return document.getElementById('connection').textContent") != "live":
            if time.monotonic() > deadline:
                raise RuntimeError("the page did not connect")
            time.sleep(0.2)
        time.sleep(2)
        idle = measure(driver, service.process.pid, args.seconds, False)
        points = int(2 * args.seconds / 2.5) + 4  # dwell 2 s + settle 0.5 s a point: both windows end mid-sweep
        body = json.dumps({"jsonrpc": "2.0", "id": 1, "method": "sweep.start",
                           "params": {"amplitude_mm": 0.026, "start_hz": 60, "stop_hz": 60 + 20 * (points - 1),
                                      "step_hz": 20, "dwell_s": 2, "settle_s": 0.5}}).encode()
        request = urllib.request.Request(daemon.url + "/rpc", body, {"Content-Type": "application/json",
                                                                      "Authorization": "Bearer " + token})
        started = json.loads(urllib.request.urlopen(request).read())
        if "error" in started:
            raise RuntimeError(started["error"]["message"])
        time.sleep(1)
        sweep = measure(driver, service.process.pid, args.seconds, True)
        sweep_cpu = measure(driver, service.process.pid, args.seconds, False)
        points_drawn = driver.execute_script("return document.getElementById('chart-sweep').dataset.points")
    finally:
        driver.quit()
        daemon.stop()
        tmp.cleanup()
    print(json.dumps({"chromium": "Debian chromium, headless=new", "cores": os.cpu_count(),
                      "load_avg_1min": round(os.getloadavg()[0], 2), "idle": idle, "sweep_frames": sweep, "sweep_cpu": sweep_cpu,
                      "sweep_points_drawn": points_drawn}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
