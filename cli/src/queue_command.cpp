#include "queue_command.hpp"

#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "exit_codes.hpp"
#include "guarded.hpp"
#include "rpc_client.hpp"

namespace rheovane::cli {
namespace {

using nlohmann::json;

// 30, not 30.0: a number as the technician typed it.
std::string num(const json& v) {
  if (!v.is_number()) return v.dump();
  std::ostringstream os;
  os << v.get<double>();
  return os.str();
}

// One line for a plan: what it sweeps, or what the operator is asked.
std::string describe(const json& item) {
  const json plan = item.value("plan", json::object());
  const std::string kind = item.value("kind", "");
  if (kind == "operator") return "\"" + plan.value("message", "") + "\"";
  const json p = plan.value("params", json::object());
  std::ostringstream os;
  if (p.contains("material")) os << p["material"].get<std::string>() << " ";
  if (kind == "amplitudes") {
    os << "A =";
    for (const auto& a : plan.value("amplitudes_mm", json::array())) os << " " << num(a);
    os << " mm";
  } else {
    os << "A = " << num(p.value("amplitude_mm", json())) << " mm";
  }
  if (p.contains("start_hz")) {
    os << ", " << num(p["start_hz"]) << ":" << num(p.value("stop_hz", json())) << ":" << num(p.value("step_hz", json(10)))
       << " Hz";
  } else if (p.contains("frequencies_hz")) {
    os << ", " << p["frequencies_hz"].size() << " frequencies";
  }
  if (kind == "repeats") os << ", " << plan.value("count", 0) << " times";
  return os.str();
}

void print_item(const std::string& place, const json& i) {
  char line[160];
  std::snprintf(
      line, sizeof line, "  %-5s %-7s %-10s %-11s %12s  ", place.c_str(), i.value("id", "").c_str(), i.value("kind", "").c_str(),
      i.value("state", "").c_str(),
      i.value("kind", "") == "operator" ? "-" : (std::to_string(std::lround(i.value("estimate_s", 0.0))) + " s").c_str());
  std::cout << line << describe(i) << "  (" << i.value("added_by", "") << ")\n";
  const auto runs = i.value("run_ids", json::array());
  const std::string message = i.value("message", "");
  if (!runs.empty()) std::cout << "        runs: " << runs.size() << " (last " << runs.back().get<std::string>() << ")\n";
  if (!message.empty() && i.value("kind", "") != "operator") std::cout << "        " << message << "\n";
  if (i.value("state", "") == "waiting")
    std::cout << "        waiting for you (\"" << message << "\"): 'rheovane queue continue' once it is done\n";
}

void print_queue(const json& q) {
  std::cout << "queue " << q.value("state", "?") << " (" << q.value("reason", "") << ")\n";
  const auto& history = q.value("history", json::array());
  if (!history.empty()) {
    std::cout << "finished (newest last, " << q.value("history_total", 0) << " in all):\n";
    for (const auto& i : history) print_item("done", i);
  }
  if (q.value("current", json()).is_object()) print_item("now", q["current"]);
  const auto& pending = q.value("pending", json::array());
  int position = 0;
  for (const auto& i : pending) print_item(std::to_string(position++), i);
  std::cout << pending.size() << " pending; about " << q.value("estimate", "0 s") << " of rig time ("
            << q.value("estimate_note", "") << ")\n";
}

template <class F>
void on_run(CLI::App* cmd, GlobalOptions& g, int& exit_code, F body) {
  cmd->callback([&g, &exit_code, body] {
    exit_code = guarded([&] {
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      const json r = body(client);
      if (g.json_output) std::cout << r.dump(2) << "\n";
      return exit_code::ok;
    });
  });
}

// The plan `queue add` describes: an operator step, an amplitude series, repeats, or one sweep.
json plan_from_options(const std::function<json()>& sweep_params, const std::string& operator_message, int count,
                       const std::vector<double>& amplitudes, bool calibration) {
  if (!operator_message.empty()) return {{"kind", "operator"}, {"message", operator_message}};
  json params = sweep_params();
  if (calibration) {
    // calibration.start's parameters only: the vane stays off and the material does not matter.
    json cal = json::object();
    for (const char* k : {"start_hz", "stop_hz", "step_hz", "frequencies_hz", "amplitude_mm", "dwell_s", "settle_s", "repeats"}) {
      if (params.contains(k)) cal[k] = params[k];
    }
    return {{"kind", "calibration"}, {"params", cal}};
  }
  if (!amplitudes.empty()) {
    if (params.contains("amplitude_mm")) {
      throw std::invalid_argument(
          "give either --amplitude-mm (one sweep) or --amplitudes-mm (one sweep per amplitude), not both");
    }
    return {{"kind", "amplitudes"}, {"amplitudes_mm", amplitudes}, {"params", params}};
  }
  if (!params.contains("amplitude_mm"))
    throw std::invalid_argument("--amplitude-mm is required (or --amplitudes-mm for a series)");
  if (count > 1) return {{"kind", "repeats"}, {"count", count}, {"params", params}};
  return {{"kind", "sweep"}, {"params", params}};
}

void add_add_command(CLI::App* queue, GlobalOptions& g, int& exit_code) {
  auto* add = queue->add_subcommand("add",
                                    "add a plan: a sweep (the options of 'sweep'), --count N repeats of it, an "
                                    "amplitude series (--amplitudes-mm), a shaker calibration (--calibration), or an "
                                    "operator step (--operator TEXT)");
  const auto sweep_params = add_sweep_options(add, false);
  auto count = std::make_shared<int>(1);
  auto amplitudes = std::make_shared<std::vector<double>>();
  auto message = std::make_shared<std::string>();
  auto position = std::make_shared<std::optional<int>>();
  auto calibration = std::make_shared<bool>(false);
  add->add_flag("--calibration", *calibration,
                "a shaker calibration over --freq at --amplitude-mm (default 0.01) instead of a sweep: the table "
                "rheovaned drives with from its next start (as 'rheovane calibrate')");
  add->add_option("--count", *count, "run the sweep this many times: the average curve and its spread (repeats plan)")
      ->check(CLI::Range(1, 100));
  add->add_option("--amplitudes-mm", *amplitudes,
                  "one sweep per amplitude, then f1(A) and omega_max = b A fitted "
                  "(comma-separated, 3 at least, e.g. 0.02,0.026,0.035)")
      ->delimiter(',');
  add->add_option("--operator", *message, "a step that waits for a person, e.g. \"load glass beads, then continue\"");
  add->add_option("--position", *position, "place among the pending plans, 0 = next (default: the end)")
      ->check(CLI::NonNegativeNumber);
  on_run(add, g, exit_code, [=](RpcClient& client) {
    json params = {{"plan", plan_from_options(sweep_params, *message, *count, *amplitudes, *calibration)}};
    if (*position) params["position"] = **position;
    const json r = client.call("queue.add", params);
    std::cerr << "added " << r.value("id", "") << " at position " << r.value("position", 0) << ": about "
              << r.value("estimate", "0 s") << " of rig time; the pending plans take about " << r.value("queue_estimate", "")
              << (r.value("state", "") == "running" ? "" : " (the queue is stopped: 'rheovane queue start')") << "\n";
    std::cout << r.value("id", "") << "\n";
    return r;
  });
}

}  // namespace

void add_queue_command(CLI::App& app, GlobalOptions& g, int& exit_code) {
  auto* queue = app.add_subcommand("queue", "the daemon's plan queue: show it (default), add plans, start, stop, edit it");
  queue->require_subcommand(0, 1);
  auto history = std::make_shared<int>(5);
  const auto show_list = [&g, history](RpcClient& client) {
    const json q = client.call("queue.list", {{"history", *history}});
    if (!g.json_output) print_queue(q);
    return q;
  };
  queue->add_option("--history", *history, "finished plans to show (default 5)")->check(CLI::Range(0, 100000));
  queue->callback([queue, &g, &exit_code, show_list] {
    if (!queue->get_subcommands().empty()) return;
    exit_code = guarded([&] {
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      const json q = show_list(client);
      if (g.json_output) std::cout << q.dump(2) << "\n";
      return exit_code::ok;
    });
  });
  on_run(queue->add_subcommand("list", "show the queue and the rig time it will take"), g, exit_code, show_list);
  add_add_command(queue, g, exit_code);
  auto id = std::make_shared<std::string>();
  auto pos = std::make_shared<int>(0);
  auto* show = queue->add_subcommand("show", "one queue item as JSON: plan, state, runs, result");
  show->add_option("ID", *id, "queue item id (q-N)")->required();
  on_run(show, g, exit_code, [&g, id](RpcClient& c) {
    const json r = c.call("queue.get", {{"id", *id}});
    if (!g.json_output) std::cout << r.dump(2) << "\n";
    return r;
  });
  auto* rm = queue->add_subcommand("rm", "remove a pending plan");
  rm->add_option("ID", *id, "queue item id (q-N)")->required();
  on_run(rm, g, exit_code, [id](RpcClient& c) {
    const json r = c.call("queue.remove", {{"id", *id}});
    std::cerr << "removed " << *id << "\n";
    return r;
  });
  auto* mv = queue->add_subcommand("mv", "move a pending plan to another place (0 = next)");
  mv->add_option("ID", *id, "queue item id (q-N)")->required();
  mv->add_option("POS", *pos, "new place among the pending plans, 0 = next")->required()->check(CLI::NonNegativeNumber);
  on_run(mv, g, exit_code, [id, pos](RpcClient& c) {
    const json r = c.call("queue.move", {{"id", *id}, {"position", *pos}});
    std::cerr << "moved " << *id << " to position " << *pos << "\n";
    return r;
  });
  on_run(queue->add_subcommand("clear", "remove every pending plan"), g, exit_code, [](RpcClient& c) {
    const json r = c.call("queue.clear");
    std::cerr << "removed " << r.value("removed", 0) << " pending plans\n";
    return r;
  });
  on_run(queue->add_subcommand("start", "work through the pending plans"), g, exit_code, [](RpcClient& c) {
    const json r = c.call("queue.start");
    std::cerr << "queue " << r.value("state", "") << "\n";
    return r;
  });
  auto now = std::make_shared<bool>(false);
  auto* stop = queue->add_subcommand("stop", "stop after the current plan (--now: abort it, the rig made safe)");
  stop->add_flag("--now", *now, "abort the current plan's sweep instead of letting it finish");
  on_run(stop, g, exit_code, [now](RpcClient& c) {
    const json r = c.call("queue.stop", {{"now", *now}});
    std::cerr << "queue " << r.value("state", "") << (*now ? ": the current plan is being aborted" : "") << "\n";
    return r;
  });
  on_run(queue->add_subcommand("continue", "go on after an operator step"), g, exit_code, [](RpcClient& c) {
    const json r = c.call("queue.continue");
    std::cerr << "continued " << r.value("continued", "") << "\n";
    return r;
  });
}

}  // namespace rheovane::cli
