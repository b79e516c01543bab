// The dashboard's charts, all drawn by uPlot (axes, scales, log axes, bands, points, legend,
// cursor). What uPlot has no option for, error bars and labelled vertical marks (f, 2f, 3f, f/2 on a
// spectrum; f1, f^max, f2 and the theory line on omega(f)), is added through uPlot's own plugin
// hook ("draw"), placed with its valToPos: a few strokes on its canvas, not a chart of our own.
import uPlot from "../lib/uPlot.esm.js";

export const regimeColours = {
  frictional: "#7a7a7a",
  fluidized: "#1f77b4",
  recovered: "#2ca02c",
  other: "#d62728",
};
export const runPalette = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#e377c2"];

function cssPx(u, v) { return v * (u.pxRatio || devicePixelRatio || 1); }

// Whiskers for every series that carries `err` (an array aligned with the x values).
function errorBarsPlugin() {
  return {
    hooks: {
      draw: [(u) => {
        const ctx = u.ctx;
        ctx.save();
        ctx.lineWidth = cssPx(u, 1);
        u.series.forEach((s, i) => {
          if (i === 0 || !s.show || !s.err) return;
          const xs = u.data[0], ys = u.data[i];
          ctx.strokeStyle = s.stroke && typeof s.stroke === "function" ? s.stroke(u, i) : s.stroke;
          ctx.beginPath();
          for (let j = 0; j < xs.length; j++) {
            const y = ys[j], e = s.err[j];
            if (y == null || e == null || !(e > 0)) continue;
            const px = u.valToPos(xs[j], "x", true);
            const lo = u.valToPos(y - e, s.scale || "y", true), hi = u.valToPos(y + e, s.scale || "y", true);
            const cap = cssPx(u, 3);
            ctx.moveTo(px, lo); ctx.lineTo(px, hi);
            ctx.moveTo(px - cap, lo); ctx.lineTo(px + cap, lo);
            ctx.moveTo(px - cap, hi); ctx.lineTo(px + cap, hi);
          }
          ctx.stroke();
        });
        ctx.restore();
      }],
    },
  };
}

// Labelled vertical marks: chart.marks = [{x, err?, label, colour, dash?}] (err: a shaded ± band).
function marksPlugin(chart) {
  return {
    hooks: {
      draw: [(u) => {
        const ctx = u.ctx, top = u.bbox.top, height = u.bbox.height;
        const [xmin, xmax] = [u.scales.x.min, u.scales.x.max];
        ctx.save();
        ctx.font = `${cssPx(u, 11)}px sans-serif`;
        chart.marks.forEach((m, k) => {
          if (!(m.x > 0) && u.scales.x.distr === 3) return;
          if (m.x == null || m.x < xmin || m.x > xmax) return;
          const px = u.valToPos(m.x, "x", true);
          if (m.err > 0) {
            const a = u.valToPos(Math.max(xmin, m.x - m.err), "x", true);
            const b = u.valToPos(Math.min(xmax, m.x + m.err), "x", true);
            ctx.fillStyle = m.colour + "22";
            ctx.fillRect(a, top, b - a, height);
          }
          ctx.strokeStyle = m.colour;
          ctx.fillStyle = m.colour;
          ctx.lineWidth = cssPx(u, 1.5);
          ctx.setLineDash(m.dash ? [cssPx(u, 5), cssPx(u, 4)] : []);
          ctx.beginPath(); ctx.moveTo(px, top); ctx.lineTo(px, top + height); ctx.stroke();
          ctx.fillText(m.label, px + cssPx(u, 3), top + cssPx(u, 12 + 12 * (k % 3)));
        });
        ctx.restore();
      }],
    },
  };
}

// Axes of omega(f) with a margin, so points at 0 rad/s or at the sweep's ends are not on the frame.
const padded = {
  x: { time: false, range: (u, min, max) => (min == null ? [0, 1] : [min - 0.03 * (max - min || 10), max + 0.03 * (max - min || 10)]) },
  y: { range: (u, min, max) => (min == null ? [0, 1] : [Math.min(0, min) - 0.06 * (max - min || 0.1), max + 0.08 * (max - min || 0.1)]) },
};

function sizeOf(el, height) {
  return { width: Math.max(240, el.clientWidth - 4), height };
}

// A chart that follows its container's width.
function mount(el, opts, data) {
  const plot = new uPlot({ ...opts, ...sizeOf(el, opts.height) }, data, el);
  let width = plot.width;
  // Resized in the next frame, and only when the width changed: no resize loop.
  new ResizeObserver(() => requestAnimationFrame(() => {
    const size = sizeOf(el, opts.height);
    if (size.width !== width) {
      width = size.width;
      plot.setSize(size);
    }
  })).observe(el);
  return plot;
}

// Rolling omega(t) with its ±1 standard-error band.
export function omegaTimeChart(el) {
  const opts = {
    height: 220,
    scales: { x: { time: false } },
    axes: [{ label: "rig time t (s)" }, { label: "ω (rad/s)" }],
    series: [
      { label: "t (s)" },
      { label: "ω", stroke: "#1f77b4", width: 2, spanGaps: false, value: (u, v) => v == null ? "–" : v.toFixed(4) },
      { label: "ω − se", stroke: "#1f77b455", width: 1, value: (u, v) => v == null ? "–" : v.toFixed(4) },
      { label: "ω + se", stroke: "#1f77b455", width: 1, value: (u, v) => v == null ? "–" : v.toFixed(4) },
    ],
    bands: [{ series: [3, 2], fill: "#1f77b422" }],
    legend: { live: true },
  };
  return mount(el, opts, [[], [], [], []]);
}

// Rolling theta(t): each live.signals bin's middle value (theta moves little within a 10 ms bin).
export function thetaTimeChart(el) {
  const opts = {
    height: 200,
    scales: { x: { time: false } },
    axes: [{ label: "rig time t (s)" }, { label: "θ (rad)" }],
    series: [
      { label: "t (s)" },
      { label: "θ", stroke: "#8c564b", width: 1.5, value: (u, v) => v == null ? "–" : v.toFixed(3) },
    ],
    legend: { live: true },
  };
  return mount(el, opts, [[], []]);
}

// Rolling Delta Z(t) as the envelope of its bins: each bin's min and max with the band between
// (the drive's oscillation, 30-700 Hz, is far finer than a minute-wide chart can draw).
export function dzTimeChart(el) {
  const opts = {
    height: 200,
    scales: { x: { time: false } },
    axes: [{ label: "rig time t (s)" }, { label: "ΔZ (mm)", size: 60 }],
    series: [
      { label: "t (s)" },
      { label: "ΔZ min", stroke: "#2ca02c", width: 1, value: (u, v) => v == null ? "–" : v.toFixed(4) },
      { label: "ΔZ max", stroke: "#2ca02c", width: 1, value: (u, v) => v == null ? "–" : v.toFixed(4) },
    ],
    bands: [{ series: [2, 1], fill: "#2ca02c44" }],
    legend: { live: true },
  };
  return mount(el, opts, [[], [], []]);
}

// The Delta Z spectrum on log-log axes with the drive's lines marked.
export function spectrumChart(el) {
  const chart = { marks: [] };
  const opts = {
    height: 220,
    scales: { x: { time: false, distr: 3 }, y: { distr: 3 } },
    axes: [{ label: "frequency (Hz)" },
           { label: "ΔZ PSD (mm²/Hz)", size: 70, values: (u, splits) => splits.map((v) => v == null ? "" : v.toExponential(0)) }],
    series: [
      { label: "f (Hz)", value: (u, v) => v == null ? "–" : v.toFixed(1) },
      { label: "PSD", stroke: "#444", width: 1, value: (u, v) => v == null ? "–" : v.toExponential(2) },
    ],
    plugins: [marksPlugin(chart)],
  };
  chart.plot = mount(el, opts, [[], []]);
  return chart;
}

// omega(f): one series per regime (points with error bars), transitions and theory as marks.
export function sweepChart(el) {
  const chart = { marks: [] };
  const regimes = Object.keys(regimeColours);
  const opts = {
    height: 280,
    scales: padded,
    axes: [{ label: "drive frequency f (Hz)" }, { label: "ω (rad/s)" }],
    series: [{ label: "f (Hz)" }].concat(regimes.map((r) => ({
      label: r, stroke: regimeColours[r], paths: () => null, err: [],
      points: { show: true, size: 7, fill: regimeColours[r] },
      value: (u, v) => v == null ? "–" : v.toFixed(4),
    }))),
    plugins: [errorBarsPlugin(), marksPlugin(chart)],
  };
  chart.plot = mount(el, opts, [[]].concat(regimes.map(() => [])));
  chart.regimes = regimes;
  return chart;
}

// Several runs' omega(f) overlaid: rebuilt whenever the set of runs changes (a few times a minute).
export function overlayChart(el, runs) {
  el.replaceChildren();
  const chart = { marks: [] };
  const xs = [...new Set(runs.flatMap((r) => r.points.map((p) => p.frequency_hz)))].sort((a, b) => a - b);
  const series = [{ label: "f (Hz)" }];
  const data = [xs];
  runs.forEach((r, i) => {
    const colour = runPalette[i % runPalette.length];
    const byF = new Map(r.points.filter((p) => p.repeat === 0 || p.repeat == null).map((p) => [p.frequency_hz, p]));
    const ys = xs.map((f) => byF.has(f) ? byF.get(f).omega_rad_s : null);
    const err = xs.map((f) => byF.has(f) ? byF.get(f).omega_err_rad_s : null);
    series.push({ label: r.label, stroke: colour, width: 1.5, spanGaps: true, err,
                  points: { show: true, size: 6, fill: colour }, value: (u, v) => v == null ? "–" : v.toFixed(4) });
    data.push(ys);
    const t = r.transitions || {};
    if (t.f1_hz != null) chart.marks.push({ x: t.f1_hz, err: t.f1_err_hz, label: `f1 ${r.short}`, colour });
    if (t.f2_hz != null) chart.marks.push({ x: t.f2_hz, err: t.f2_err_hz, label: `f2 ${r.short}`, colour, dash: true });
  });
  const opts = {
    height: 300,
    scales: padded,
    axes: [{ label: "drive frequency f (Hz)" }, { label: "ω (rad/s)" }],
    series,
    plugins: [errorBarsPlugin(), marksPlugin(chart)],
  };
  chart.plot = mount(el, opts, data);
  return chart;
}

// Marks for a sweep's transitions: f1 ± err, f^max, f2 ± err and the theory f1 = √(g/A)/2π.
export function transitionMarks(t) {
  const marks = [];
  if (!t) return marks;
  if (t.f1_theory_hz != null) marks.push({ x: t.f1_theory_hz, label: "√(g/A)/2π", colour: "#555555", dash: true });
  if (t.f1_hz != null) marks.push({ x: t.f1_hz, err: t.f1_err_hz, label: "f1", colour: "#d62728" });
  if (t.f_max_hz != null) marks.push({ x: t.f_max_hz, label: "fmax", colour: "#9467bd" });
  if (t.f2_hz != null) marks.push({ x: t.f2_hz, err: t.f2_err_hz, label: "f2", colour: "#2ca02c" });
  return marks;
}

// Marks for a spectrum of a point driven at f: the drive line, its harmonics and the subharmonic.
export function driveMarks(f) {
  if (!(f > 0)) return [];
  return [
    { x: f / 2, label: "f/2", colour: "#ff7f0e", dash: true },
    { x: f, label: "f", colour: "#d62728" },
    { x: 2 * f, label: "2f", colour: "#9467bd", dash: true },
    { x: 3 * f, label: "3f", colour: "#8c564b", dash: true },
  ];
}
