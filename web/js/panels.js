// The dashboard's panels that are tables and forms: the rig's readbacks, the operator's
// controls (sweep.start with the CLI's parameters, abort, pause/resume, reset) and the stored runs.
import { overlayChart } from "./charts.js";

const $ = (id) => document.getElementById(id);

export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v == null) continue;  // an attribute left out (disabled: null)
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c instanceof Node ? c : document.createTextNode(c == null ? "" : String(c)));
  return e;
}

export function fmt(x, digits = 3) {
  return x == null || Number.isNaN(x) ? "–" : Number(x).toFixed(digits);
}

// --- the rig ---------------------------------------------------------------------------------

function instrumentRow(role, inst) {
  const status = inst.status || (inst.endpoint ? "streaming" : "–");
  const ok = !inst.status || inst.status === "ok";
  return el("tr", { title: inst.endpoint || "" }, el("td", {}, role), el("td", {}, inst.name || ""),
            el("td", { class: ok ? "ok" : "bad" }, status + (inst.message ? ": " + inst.message : "")));
}

export function renderRig(status) {
  const state = status.state || "unknown";
  const badge = $("rig-state");
  badge.textContent = state;
  badge.className = "badge state-" + state;
  $("rig-reason").textContent = status.reason || "";
  const sh = status.shaker || {}, mo = status.motor || {};
  $("rig-shaker").textContent =
    `${sh.output_on ? "on" : "off"} · f = ${fmt(sh.frequency_hz, 1)} Hz · A = ${fmt(sh.amplitude_mm, 4)} mm`;
  $("rig-motor").textContent =
    `${mo.output_on ? "on" : "off"} · V = ${fmt(mo.voltage_v, 2)} V · I = ${fmt(mo.current_a, 3)} A`;
  $("rig-description").textContent = status.description || "";
  const rows = [];
  for (const role of ["shaker", "motor", "encoder", "laser"]) if (status[role]) rows.push(instrumentRow(role, status[role]));
  $("rig-instruments").replaceChildren(...rows);
  const locks = (status.interlocks || []).map((i) => el("li", { class: i.tripped ? "bad" : i.judged ? "ok" : "dim",
    title: i.detail || "" }, `${i.tripped ? "TRIPPED " : ""}${i.name}${i.value != null ? ` = ${fmt(i.value, 2)} ${i.unit}` : ""}`));
  $("rig-interlocks").replaceChildren(...locks);
  $("rig-fault").textContent = status.fault ? "fault: " + JSON.stringify(status.fault) : "";
  $("btn-pause").disabled = state !== "running";
  $("btn-resume").disabled = state !== "paused" && state !== "suspended";
  $("btn-reset").disabled = state !== "faulted";
  $("btn-abort").disabled = !status.sweep_running;
}

// --- the controls ----------------------------------------------------------------------------

// Which form field a daemon parameter belongs to: its -32602 message is shown next to it.
const fieldOf = {
  amplitude_mm: "amplitude", material: "material", start_hz: "freq", stop_hz: "freq", step_hz: "freq",
  frequencies_hz: "freq", dwell_s: "dwell", settle_s: "settle", repeats: "repeats", motor_voltage_v: "motor",
};

export function clearErrors() {
  for (const e of document.querySelectorAll(".field-error")) e.textContent = "";
  $("form-message").textContent = "";
  $("form-message").className = "";
}

function showError(field, message) {
  const target = field && document.querySelector(`.field-error[data-for="${field}"]`);
  if (target) target.textContent = message;
  else {
    $("form-message").textContent = message;
    $("form-message").className = "bad";
  }
}

function numberField(params, id, name) {
  const v = $(id).value.trim();
  if (v !== "") params[name] = Number(v);
}

// The form as sweep.start's parameters; the frequencies as the CLI takes them (start:stop:step,
// upwards or downwards, or a comma-separated list). Throws [field, message] for what the daemon
// could not be asked at all.
export function sweepParams() {
  const params = {};
  numberField(params, "amplitude", "amplitude_mm");
  const material = $("material").value;
  if (material) params.material = material;
  const freq = $("freq").value.trim();
  if (freq.includes(":")) {
    const parts = freq.split(":").map(Number);
    if (parts.length < 2 || parts.length > 3 || parts.some(Number.isNaN)) {
      throw ["freq", "frequencies: start:stop:step in Hz (e.g. 30:700:20), or a comma-separated list"];
    }
    [params.start_hz, params.stop_hz] = parts;
    if (parts.length === 3) params.step_hz = parts[2];
  } else if (freq !== "") {
    const list = freq.split(",").map((x) => Number(x.trim()));
    if (list.some(Number.isNaN)) throw ["freq", "frequencies: a comma-separated list of numbers in Hz"];
    params.frequencies_hz = list;
  }
  numberField(params, "dwell", "dwell_s");
  numberField(params, "settle", "settle_s");
  numberField(params, "repeats", "repeats");
  numberField(params, "motor", "motor_voltage_v");
  return params;
}

// A refusal of sweep.start or queue.add: a -32602 naming a parameter goes next to its field
// (the same message as the CLI prints), anything else under the form.
export function showDaemonError(method, e) {
  const named = /invalid parameter '([a-z_]+)'/.exec(e.message);
  if (e.code === -32602 && named && fieldOf[named[1]]) showError(fieldOf[named[1]], e.message);
  else showError(null, e.code === -32602 ? e.message : `${method}: ${e.message} (${e.code})`);
}

// The form's own refusal (a frequency text that is neither a range nor a list), else the params.
export function formParams() {
  try {
    return sweepParams();
  } catch ([field, message]) {
    showError(field, message);
    return null;
  }
}

export function showFormMessage(text, ok = true) {
  $("form-message").textContent = text;
  $("form-message").className = ok ? "ok" : "bad";
}

export function bindControls(daemon, onChange) {
  const act = async (method, params, what) => {
    clearErrors();
    try {
      await daemon.call(method, params);
      $("form-message").textContent = what;
      $("form-message").className = "ok";
    } catch (e) {
      showError(null, `${method}: ${e.message} (${e.code})`);
    }
    onChange();
  };
  $("sweep-form").addEventListener("submit", async (event) => {
    event.preventDefault();
    clearErrors();
    const params = formParams();
    if (!params) return;
    try {
      const r = await daemon.call("sweep.start", params);
      showFormMessage(`started ${r.run_id}: ${r.points} points, ${r.first_hz}–${r.last_hz} Hz, ` +
                      `material ${r.material} (${r.material_from})${r.note ? "; " + r.note : ""}`);
    } catch (e) {
      showDaemonError("sweep.start", e);
    }
    onChange();
  });
  $("btn-abort").addEventListener("click", () => act("sweep.abort", {}, "abort sent: shaker and motor off"));
  $("btn-pause").addEventListener("click", () => act("sweep.pause", {}, "pause at the end of this point"));
  $("btn-resume").addEventListener("click", () => act("sweep.resume", {}, "resumed"));
  $("btn-reset").addEventListener("click", () => act("rig.reset", {}, "fault cleared"));
}

// --- the runs --------------------------------------------------------------------------------

export class RunsPanel {
  constructor(daemon) {
    this.daemon = daemon;
    this.runs = [];
    this.opened = new Map();  // id -> run.get result, in the order opened
    for (const id of ["filter-material", "filter-amplitude", "filter-date", "filter-state"]) {
      $(id).addEventListener("input", () => this.renderList());
    }
    $("runs-refresh").addEventListener("click", () => this.refresh());
  }

  async refresh() {
    try {
      this.runs = (await this.daemon.call("run.list")).runs;
      $("runs-message").textContent = "";
    } catch (e) {
      $("runs-message").textContent = "run.list: " + e.message;
    }
    this.renderList();
  }

  matches(r) {
    const material = $("filter-material").value, state = $("filter-state").value;
    const amplitude = $("filter-amplitude").value.trim(), date = $("filter-date").value;
    if (material && r.material !== material) return false;
    if (state && r.state !== state) return false;
    if (amplitude !== "" && Math.abs(Number(amplitude) - r.amplitude_mm) > 5e-4) return false;
    if (date && !(r.start_time || "").startsWith(date)) return false;
    return true;
  }

  renderList() {
    const shown = this.runs.filter((r) => this.matches(r));
    const rows = shown.map((r) => {
      const t = r.transitions || {};
      return el("tr", { "data-run": r.id },
        el("td", {}, el("button", { class: "link", onclick: () => this.open(r.id) }, r.id)),
        el("td", {}, (r.start_time || "").replace("T", " ").slice(0, 19)),
        el("td", {}, r.material), el("td", {}, fmt(r.amplitude_mm, 4)),
        el("td", { class: "state-" + r.state }, r.state), el("td", {}, r.points_done ?? ""),
        el("td", {}, t.f1_hz != null ? `${fmt(t.f1_hz, 1)} ± ${fmt(t.f1_err_hz, 1)}` : "–"),
        el("td", {}, t.f2_hz != null ? `${fmt(t.f2_hz, 1)} ± ${fmt(t.f2_err_hz, 1)}` : "–"),
        el("td", {},
          el("button", { class: "download", "data-kind": "h5", onclick: () => this.download(r.id, "h5") }, "HDF5"), " ",
          el("button", { class: "download", "data-kind": "csv", onclick: () => this.download(r.id, "csv") }, "CSV")));
    });
    $("runs-table").replaceChildren(...rows);
    $("runs-count").textContent = `${shown.length} of ${this.runs.length} runs`;
  }

  async download(id, kind) {
    try {
      await this.daemon.download(`/runs/${encodeURIComponent(id)}.${kind}`, `${id}.${kind}`);
      $("runs-message").textContent = `downloaded ${id}.${kind}`;
    } catch (e) {
      $("runs-message").textContent = e.message;
    }
  }

  async open(id) {
    try {
      this.opened.set(id, await this.daemon.call("run.get", { id }));
    } catch (e) {
      $("runs-message").textContent = "run.get: " + e.message;
      return;
    }
    this.renderOpened();
  }

  close(id) {
    this.opened.delete(id);
    this.renderOpened();
  }

  renderOpened() {
    const runs = [...this.opened.values()].map((r) => ({
      ...r, short: r.id.replace(/^run-\d{8}-/, ""), label: `${r.id.replace(/^run-\d{8}-/, "")} ${r.material} A=${r.amplitude_mm} mm`,
    }));
    const chips = runs.map((r) => el("span", { class: "chip" }, r.label, " ",
      el("button", { class: "link", title: "remove from the overlay", onclick: () => this.close(r.id) }, "×")));
    $("runs-opened").replaceChildren(...chips);
    const box = $("runs-chart");
    box.dataset.runs = String(runs.length);
    if (runs.length === 0) {
      box.replaceChildren();
      $("runs-transitions").replaceChildren();
      return;
    }
    overlayChart(box, runs);
    const rows = runs.map((r) => {
      const t = r.transitions || {};
      return el("tr", {}, el("td", {}, r.label), el("td", {}, `${fmt(t.f1_hz, 1)} ± ${fmt(t.f1_err_hz, 1)}`),
                el("td", {}, fmt(t.f_max_hz, 1)), el("td", {}, `${fmt(t.f2_hz, 1)} ± ${fmt(t.f2_err_hz, 1)}`),
                el("td", {}, fmt(t.f1_theory_hz, 1)), el("td", {}, fmt(t.omega_max_rad_s, 4)), el("td", { class: "dim" }, t.note || ""));
    });
    $("runs-transitions").replaceChildren(...rows);
  }
}
