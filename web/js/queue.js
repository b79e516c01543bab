// The plan-queue panel: the queue as queue.list gives it (state and reason, the current plan, the
// pending ones in order, a short history whose runs open in the runs panel, the time it will
// take), redrawn at every queue.changed notification (a slow refresh besides, in case one was
// missed across a reconnect), and an operator's controls: add the sweep form's plan or an
// operator step, start, stop after the current plan or now, remove, move, clear, continue.
import { el, clearErrors, formParams, showDaemonError, showFormMessage } from "./panels.js";

const $ = (id) => document.getElementById(id);
const historyShown = 8;
const safetyRefreshMs = 15000;

// "1 h 05 min", "12 min 30 s", "45 s": the rig time a plan or the queue will take.
export function duration(seconds) {
  if (!(seconds >= 0)) return "–";
  const s = Math.round(seconds);
  if (s >= 3600) return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")} min`;
  if (s >= 60) return `${Math.floor(s / 60)} min${s % 60 ? ` ${s % 60} s` : ""}`;
  return `${s} s`;
}

function frequencies(p) {
  if (Array.isArray(p.frequencies_hz)) {
    const f = p.frequencies_hz;
    return f.length > 4 ? `${f.length} frequencies ${f[0]}…${f[f.length - 1]} Hz` : `${f.join(", ")} Hz`;
  }
  return `${p.start_hz ?? "?"}:${p.stop_hz ?? "?"}${p.step_hz != null ? ":" + p.step_hz : ""} Hz`;
}

// One line saying what a plan does, from the plan as it was added.
export function planSummary(item) {
  const plan = item.plan || {}, p = plan.params || {};
  const common = () => [frequencies(p), p.dwell_s != null ? `dwell ${p.dwell_s} s` : "",
                        p.repeats > 1 ? `${p.repeats} passes` : "", p.material || ""].filter(Boolean).join(", ");
  switch (item.kind) {
    case "operator": return `“${plan.message ?? item.message ?? ""}”`;
    case "sweep": return `A = ${p.amplitude_mm} mm, ${common()}`;
    case "repeats": return `${plan.count} × A = ${p.amplitude_mm} mm, ${common()}`;
    case "amplitudes": return `A = ${(plan.amplitudes_mm || []).join(", ")} mm, ${common()}`;
    default: return JSON.stringify(plan);
  }
}

export class QueuePanel {
  constructor(daemon, openRun) {
    this.daemon = daemon;
    this.openRun = openRun;
    this.busy = false;
    this.again = false;
    this.last = null;
    this.bind();
    setInterval(() => this.refresh(), safetyRefreshMs);
  }

  // queue.list, one call in flight: a burst of notifications costs one more call, not one each.
  async refresh() {
    if (this.busy) {
      this.again = true;
      return;
    }
    this.busy = true;
    try {
      this.last = await this.daemon.call("queue.list", { history: historyShown });
      this.render(this.last);
      $("queue-message").textContent = "";
    } catch (e) {
      $("queue-message").textContent = "queue.list: " + e.message;
    } finally {
      this.busy = false;
    }
    if (this.again) {
      this.again = false;
      this.refresh();
    }
  }

  async act(method, params, done) {
    $("queue-message").textContent = "";
    try {
      const r = await this.daemon.call(method, params);
      $("queue-message").textContent = done(r);
      $("queue-message").className = "ok";
    } catch (e) {
      $("queue-message").textContent = `${method}: ${e.message} (${e.code})`;
      $("queue-message").className = "bad";
    }
    this.refresh();
  }

  bind() {
    $("btn-queue-add").addEventListener("click", () => this.addSweep());
    $("queue-operator-form").addEventListener("submit", (event) => {
      event.preventDefault();
      const message = $("queue-operator-text").value.trim();
      this.act("queue.add", { plan: { kind: "operator", message } }, (r) => `added ${r.id}: operator step`);
    });
    $("btn-queue-start").addEventListener("click", () => this.act("queue.start", {}, () => "queue started"));
    $("btn-queue-stop").addEventListener("click", () => this.act("queue.stop", {}, () => "the queue stops after the current plan"));
    $("btn-queue-stop-now").addEventListener("click", () => this.act("queue.stop", { now: true }, () => "stopped now: the sweep is aborted"));
    $("btn-queue-continue").addEventListener("click", () => this.act("queue.continue", {}, () => "continued"));
    $("btn-queue-clear").addEventListener("click", () => {
      const n = this.last ? this.last.pending.length : 0;
      if (!window.confirm(`Remove all ${n} pending plans from the queue? (the running one and the history stay)`)) return;
      this.act("queue.clear", {}, () => "pending plans cleared");
    });
  }

  // The sweep form's plan, checked by the daemon as sweep.start would: its refusal goes next to
  // the field it names.
  async addSweep() {
    clearErrors();
    const params = formParams();
    if (!params) return;
    try {
      const r = await this.daemon.call("queue.add", { plan: { kind: "sweep", params } });
      showFormMessage(`queued ${r.id} at position ${r.position}: ${r.estimate ?? duration(r.estimate_s)}`);
    } catch (e) {
      showDaemonError("queue.add", e);
    }
    this.refresh();
  }

  render(q) {
    const badge = $("queue-state");
    badge.textContent = q.state;
    badge.className = "badge queue-" + q.state;
    $("queue-reason").textContent = q.reason || "";
    const planned = q.pending.length || q.current;
    $("queue-estimate").textContent = !planned ? "nothing to run: add a plan from the sweep form or an operator step" :
      `${q.pending.length} pending${q.current ? " + 1 current" : ""}; ` +
      `about ${q.estimate || duration(q.estimate_s)} of rig time` + (q.operator_steps ? ` and ${q.operator_steps === 1 ? "the operator step" : q.operator_steps + " operator steps"}` : "");
    this.renderCurrent(q.current);
    this.renderPending(q.pending);
    this.renderHistory(q.history);
    $("btn-queue-start").disabled = q.state !== "stopped" || q.pending.length === 0;
    $("btn-queue-stop").disabled = q.state !== "running";
    $("btn-queue-stop-now").disabled = q.state === "stopped" && !q.current;
    $("btn-queue-clear").disabled = q.pending.length === 0;
  }

  renderCurrent(c) {
    const waiting = c && c.state === "waiting";
    $("queue-waiting").hidden = !waiting;
    $("queue-waiting-message").textContent = waiting ? c.message || c.plan?.message || "" : "";
    $("btn-queue-continue").disabled = !waiting;
    if (!c) {
      $("queue-current").replaceChildren(el("span", { class: "dim" }, "no plan running"));
      return;
    }
    $("queue-current").replaceChildren(el("strong", {}, c.id), ` ${c.kind} `, el("span", { class: "badge item-" + c.state }, c.state),
      " ", planSummary(c), " ", ...this.runButtons(c.run_ids));
  }

  runButtons(ids) {
    return (ids || []).map((id) => el("button", { class: "link run-link", "data-run": id, onclick: () => this.openRun(id) }, id));
  }

  renderPending(items) {
    const rows = items.map((item, k) => el("tr", { "data-item": item.id },
      el("td", {}, String(k + 1)), el("td", {}, item.id), el("td", {}, item.kind), el("td", { class: "summary" }, planSummary(item)),
      el("td", {}, item.added_by), el("td", {}, item.kind === "operator" ? "–" : duration(item.estimate_s)),
      el("td", { class: "operator-only" },
        el("button", { class: "q-up", title: "move up", disabled: k === 0 ? "" : null,
                       onclick: () => this.act("queue.move", { id: item.id, position: k - 1 }, () => `moved ${item.id} up`) }, "↑"),
        el("button", { class: "q-down", title: "move down", disabled: k === items.length - 1 ? "" : null,
                       onclick: () => this.act("queue.move", { id: item.id, position: k + 1 }, () => `moved ${item.id} down`) }, "↓"),
        el("button", { class: "q-remove", title: "remove from the queue",
                       onclick: () => this.act("queue.remove", { id: item.id }, () => `removed ${item.id}`) }, "remove"))));
    $("queue-pending").replaceChildren(...rows);
    $("queue-pending-empty").hidden = items.length > 0;
  }

  renderHistory(items) {
    const rows = [...items].reverse().map((item) => el("tr", { "data-item": item.id },
      el("td", {}, item.id), el("td", {}, item.kind), el("td", { class: "state-" + item.state }, item.state),
      el("td", { class: "summary" }, planSummary(item)), el("td", { title: item.ended_at || "" }, (item.ended_at || "").replace("T", " ").slice(0, 19)),
      el("td", {}, ...this.runButtons(item.run_ids)),
      el("td", { class: "dim outcome" }, item.kind === "operator" ? "" : item.message || "")));
    $("queue-history").replaceChildren(...rows);
    $("queue-history-empty").hidden = items.length > 0;
  }
}
