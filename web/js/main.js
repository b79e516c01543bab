// The dashboard: wires the daemon's notifications into bounded buffers and redraws what changed,
// at most once per animation frame (10 Hz omega frames and a spectrum per segment never queue
// redraws of their own); with nothing new, no frame is requested at all. window.rheovaneMetrics
// counts redraws and notifications, and its sample() records every frame's interval (bench/web).
import { Daemon, takeToken, storeToken } from "./rpc.js";
import { omegaTimeChart, thetaTimeChart, dzTimeChart, spectrumChart, sweepChart, transitionMarks, driveMarks } from "./charts.js";
import { renderRig, bindControls, RunsPanel, fmt } from "./panels.js";
import { QueuePanel } from "./queue.js";

const $ = (id) => document.getElementById(id);
const liveRateHz = 10;
const omegaWindow = 600;  // frames kept: a minute at 10 Hz
const signalsWindowS = 60;  // theta(t) and Delta Z(t): the last minute of rig time
const signalsBins = 6600;   // a minute of live.signals bins (10 frames/s x 10 bins) and some slack
const streams = ["omega", "spectrum", "point", "sweep", "signals"];
// theta(t) and Delta Z(t) are redrawn at most every 200 ms: a minute-wide chart moves about a
// pixel per 0.1 s, and their 6000-bin redraws at 10 Hz were half the page's CPU during a sweep.
const signalsDrawMs = 200;
let lastSignalsDraw = -Infinity, signalsTimer = 0;

// A fixed-capacity ring of rows; arrays() gives the columns oldest first (for uPlot).
class Ring {
  constructor(capacity, columns) {
    this.capacity = capacity;
    this.cols = Array.from({ length: columns }, () => new Array(capacity));
    this.start = 0;
    this.size = 0;
  }
  push(...row) {
    const at = (this.start + this.size) % this.capacity;
    row.forEach((v, i) => { this.cols[i][at] = v; });
    if (this.size < this.capacity) this.size++;
    else this.start = (this.start + 1) % this.capacity;
  }
  clear() { this.start = 0; this.size = 0; }
  arrays() {
    return this.cols.map((c) => {
      const out = new Array(this.size);
      for (let i = 0; i < this.size; i++) out[i] = c[(this.start + i) % this.capacity];
      return out;
    });
  }
}

const metrics = { frames: 0, redraws: 0, messages: 0, frameMs: [], sampling: false };
// Frame intervals, measured by a requestAnimationFrame loop of its own while sampling: the
// dashboard's redraws land in those frames, so a slow redraw shows as a long interval.
metrics.sample = (on) => {
  metrics.sampling = on;
  metrics.last = undefined;
  const tick = (now) => {
    if (!metrics.sampling) return;
    if (metrics.last !== undefined) {
      metrics.frameMs.push(now - metrics.last);
      if (metrics.frameMs.length > 20000) metrics.frameMs.splice(0, 5000);
    }
    metrics.last = now;
    metrics.frames++;
    requestAnimationFrame(tick);
  };
  if (on) requestAnimationFrame(tick);
};
window.rheovaneMetrics = metrics;

const state = {
  omega: new Ring(omegaWindow, 4),
  theta: new Ring(signalsBins, 2),  // t, the bin's middle
  dz: new Ring(signalsBins, 3),     // t, min, max
  spectrum: null,
  spectrumF: 0,
  lastRegime: "",
  sweep: { runId: "", points: [], transitions: null, done: 0, total: 0, startedAt: 0, plan: null },
  dirty: new Set(),
};

let charts = {};

let frameRequested = false;
function markDirty(what) {
  state.dirty.add(what);
  if (!frameRequested) {
    frameRequested = true;
    requestAnimationFrame(frame);
  }
}

// --- live streams ----------------------------------------------------------------------------

function onOmega(p) {
  metrics.messages++;
  const w = p.omega_rad_s, se = p.stderr_rad_s;
  state.omega.push(p.t_s, w, w != null && se != null ? w - se : null, w != null && se != null ? w + se : null);
  $("live-omega-value").textContent = w == null ? "–" : `${fmt(w, 4)}${se != null ? " ± " + fmt(se, 4) : ""} rad/s`;
  $("live-phase").textContent = `point ${p.point} at ${fmt(p.f_hz, 1)} Hz: ${p.phase}` +
    (p.phase === "acquiring" ? ` (${p.samples ?? 0} samples${p.stderr_converged === false ? ", error bar not converged" : ""})`
                             : p.stationary ? " (stationary)" : "");
  markDirty("omega");
}

// Bins older than a minute before the newest go, even before the ring is full (a gap in the
// streams would otherwise keep stale minutes on the chart).
function pushBins(ring, bins, withRange) {
  const n = bins.t_s.length;
  for (let i = 0; i < n; i++) {
    // A stamp a second older than the newest kept: the rig's clock started again; so does the chart.
    if (ring.size && bins.t_s[i] < ring.cols[0][(ring.start + ring.size - 1) % ring.capacity] - 1) ring.clear();
    if (withRange) ring.push(bins.t_s[i], bins.min[i], bins.max[i]);
    else ring.push(bins.t_s[i], 0.5 * (bins.min[i] + bins.max[i]));
  }
  if (n === 0) return;
  const t = ring.cols[0], newest = bins.t_s[n - 1];
  while (ring.size > 0 && t[ring.start] < newest - signalsWindowS) {
    ring.start = (ring.start + 1) % ring.capacity;
    ring.size--;
  }
}

// For the browser test: what the Delta Z(t) chart holds (its newest second's span of min to max).
window.rheovaneSignals = () => {
  const [t, lo, hi] = state.dz.arrays();
  let min = Infinity, max = -Infinity;
  for (let i = 0; i < t.length; i++) {
    if (t[i] < t[t.length - 1] - 1) continue;
    min = Math.min(min, lo[i]);
    max = Math.max(max, hi[i]);
  }
  return { theta_points: state.theta.size, dz_points: state.dz.size, dz_span_mm: t.length ? max - min : 0 };
};

function onSignals(p) {
  metrics.messages++;
  pushBins(state.theta, p.theta, false);
  pushBins(state.dz, p.dz, true);
  if (signalsTimer) return;
  const wait = lastSignalsDraw + signalsDrawMs - performance.now();
  if (wait <= 0) markDirty("signals");
  else signalsTimer = setTimeout(() => { signalsTimer = 0; markDirty("signals"); }, wait);
}

function onSpectrum(p) {
  metrics.messages++;
  state.spectrum = p;
  state.spectrumF = p.f_hz;
  markDirty("spectrum");
}

function sweepPointFrom(point) {
  return { f: point.frequency_hz, w: point.omega_rad_s, e: point.omega_err_rad_s, regime: point.regime || "",
           index: point.index, status: point.status };
}

function onPoint(p) {
  metrics.messages++;
  const point = sweepPointFrom(p.point);
  state.lastRegime = point.regime;
  $("live-regime").textContent = point.regime ? `last point (${fmt(point.f, 1)} Hz): ${point.regime}` : "";
  if (p.run_id !== state.sweep.runId) return;
  // live.point carries the regime; sweep.progress may have put the point there without it.
  const i = state.sweep.points.findIndex((q) => q.index === point.index);
  if (i >= 0) state.sweep.points[i] = point;
  else state.sweep.points.push(point);
  markDirty("sweep");
}

function onSweepLive(p) {
  metrics.messages++;
  if (p.run_id !== state.sweep.runId) return;
  state.sweep.transitions = p.transitions;
  state.sweep.done = p.done;
  state.sweep.total = p.total;
  markDirty("sweep");
}

function onStarted(run) {
  state.sweep = { runId: run.id, points: [], transitions: null, done: 0, total: 0, startedAt: performance.now(),
                  plan: run.plan, state: "running" };
  state.sweep.total = (run.plan?.frequencies_hz?.length || 0) * (run.plan?.repeats || 1);
  state.omega.clear();
  markDirty("sweep");
  markDirty("omega");
  refreshRig();
}

function onProgress(p) {
  if (p.run_id !== state.sweep.runId) return;
  state.sweep.done = p.done;
  state.sweep.total = p.total;
  if (!state.sweep.points.some((q) => q.index === p.point.index)) state.sweep.points.push(sweepPointFrom(p.point));
  markDirty("sweep");
}

function onFinished(run) {
  if (run.id === state.sweep.runId) {
    state.sweep.state = run.state || "ended";
    if (run.transitions) state.sweep.transitions = run.transitions;
    if (run.points) state.sweep.points = run.points.map(sweepPointFrom);
    markDirty("sweep");
  }
  refreshRig();
  runs.refresh();
}

// --- drawing, once per animation frame --------------------------------------------------------

function drawOmega() {
  charts.omega.setData(state.omega.arrays());
  $("chart-omega").dataset.frames = String(state.omega.size);
}

function drawSignals() {
  lastSignalsDraw = performance.now();
  charts.theta.setData(state.theta.arrays());
  charts.dz.setData(state.dz.arrays());
  $("chart-theta").dataset.points = String(state.theta.size);
  $("chart-dz").dataset.points = String(state.dz.size);
}

function drawSpectrum() {
  const s = state.spectrum;
  const fs = [], ps = [];
  for (let i = 0; i < s.frequency_hz.length; i++) {
    if (s.frequency_hz[i] > 0) {  // log axes: no 0 Hz bin, no zero power
      fs.push(s.frequency_hz[i]);
      ps.push(s.power_mm2_per_hz[i] > 0 ? s.power_mm2_per_hz[i] : null);
    }
  }
  charts.spectrum.marks = driveMarks(s.f_hz);
  charts.spectrum.plot.setData([fs, ps]);
  $("spectrum-caption").textContent = `point ${s.point}, driven at f = ${fmt(s.f_hz, 1)} Hz, ` +
    `${s.segments} Welch segment${s.segments === 1 ? "" : "s"}` + (state.lastRegime ? `; regime of the last point: ${state.lastRegime}` : "");
}

function drawSweep() {
  const sw = state.sweep;
  const pts = [...sw.points].sort((a, b) => a.f - b.f);
  const xs = pts.map((p) => p.f);
  const regimes = charts.sweep.regimes;
  const data = [xs];
  regimes.forEach((r, k) => {
    const mine = (p) => (p.regime === r) || (r === "other" && !regimes.slice(0, -1).includes(p.regime));
    data.push(pts.map((p) => mine(p) ? p.w : null));
    charts.sweep.plot.series[k + 1].err = pts.map((p) => mine(p) ? p.e : null);
  });
  charts.sweep.marks = transitionMarks(sw.transitions);
  charts.sweep.plot.setData(data);
  $("chart-sweep").dataset.points = String(pts.length);
  const t = sw.transitions || {};
  $("sweep-run").textContent = sw.runId ? `${sw.runId}${sw.state && sw.state !== "running" ? " (" + sw.state + ")" : ""}` : "no sweep yet";
  $("sweep-f1").textContent = t.f1_hz != null ? `${fmt(t.f1_hz, 1)} ± ${fmt(t.f1_err_hz, 1)} Hz` : "–";
  $("sweep-fmax").textContent = t.f_max_hz != null ? `${fmt(t.f_max_hz, 1)} Hz` : "–";
  $("sweep-f2").textContent = t.f2_hz != null ? `${fmt(t.f2_hz, 1)} ± ${fmt(t.f2_err_hz, 1)} Hz` : "–";
  $("sweep-theory").textContent = t.f1_theory_hz != null ? `${fmt(t.f1_theory_hz, 1)} Hz` : "–";
  $("sweep-note").textContent = t.note || "";
  const total = sw.total || 0, done = Math.min(sw.done || 0, total);
  $("sweep-progress").max = Math.max(1, total);
  $("sweep-progress").value = done;
  let left = "";
  if (sw.state === "running" && done > 0 && done < total) {
    const perPoint = (performance.now() - sw.startedAt) / 1000 / done;
    left = `, about ${Math.ceil(perPoint * (total - done))} s left`;
  }
  $("sweep-progress-text").textContent = total ? `${done} / ${total} points${left}` : "";
}

function frame() {
  frameRequested = false;
  metrics.redraws++;
  if (state.dirty.has("omega")) drawOmega();
  if (state.dirty.has("signals")) drawSignals();
  if (state.dirty.has("spectrum") && state.spectrum) drawSpectrum();
  if (state.dirty.has("sweep")) drawSweep();
  state.dirty.clear();
}

// --- the rig, polled ---------------------------------------------------------------------------

let daemon, runs, queue;

async function refreshRig() {
  try {
    renderRig(await daemon.call("rig.status"));
    $("auth-message").textContent = "";
  } catch (e) {
    if (e.code === -32004) askForToken(e.message);
    else $("rig-reason").textContent = "rig.status: " + e.message;
  }
}

// A sweep already running when the page opens: its points so far, from sweep.status.
async function catchUp() {
  try {
    const s = await daemon.call("sweep.status");
    if (s.run && s.run.id) {
      onStarted(s.run);
      state.sweep.state = s.run.state;
      state.sweep.points = (s.run.points || []).map(sweepPointFrom);
      state.sweep.done = s.progress?.done ?? state.sweep.points.length;
      state.sweep.total = s.progress?.total ?? state.sweep.total;
      if (s.run.transitions) state.sweep.transitions = s.run.transitions;
      markDirty("sweep");
    }
  } catch (e) { /* shown by refreshRig */ }
}

// An operator's controls only for a token that may use them (the daemon's own word, in its
// reply to live.subscribe); an observer sees the panels and a note instead. With [auth] mode =
// "none" there is no role and nothing is refused.
function showRole(subscription) {
  const observer = subscription.role === "observer";
  document.body.classList.toggle("may-operate", !observer);
  $("observer-note").hidden = !observer;
}

function askForToken(message) {
  $("auth").hidden = false;
  $("auth-message").textContent = message;
}

function start() {
  const token = takeToken();
  daemon = new Daemon(token);
  charts = {
    omega: omegaTimeChart($("chart-omega")),
    spectrum: spectrumChart($("chart-spectrum")),
    sweep: sweepChart($("chart-sweep")),
    theta: thetaTimeChart($("chart-theta")),
    dz: dzTimeChart($("chart-dz")),
  };
  runs = new RunsPanel(daemon);
  queue = new QueuePanel(daemon, (id) => runs.open(id));
  daemon.on("live.omega", onOmega);
  daemon.on("live.spectrum", onSpectrum);
  daemon.on("live.signals", onSignals);
  daemon.on("queue.changed", () => queue.refresh());
  daemon.on("live.point", onPoint);
  daemon.on("live.sweep", onSweepLive);
  daemon.on("sweep.started", onStarted);
  daemon.on("sweep.progress", onProgress);
  daemon.on("sweep.finished", onFinished);
  daemon.on("rig.state", () => refreshRig());
  daemon.onConnection = (up, subscription) => {
    $("connection").textContent = up ? "live" : "reconnecting…";
    $("connection").className = "badge " + (up ? "ok" : "bad");
    if (up) {
      showRole(subscription);
      queue.refresh();  // what changed while the connection was down
    }
  };
  bindControls(daemon, refreshRig);
  $("auth-form").addEventListener("submit", (event) => {
    event.preventDefault();
    storeToken($("auth-token").value);
    window.location.reload();
  });
  if (!token) askForToken("Paste a token (rheovaned printed the local one's file at start), or open /?token=TOKEN.");
  daemon.connect(liveRateHz, streams);
  refreshRig();
  catchUp();
  runs.refresh();
  queue.refresh();
  setInterval(refreshRig, 1000);
}

start();
