#include "commands.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>

#include "exit_codes.hpp"
#include "format.hpp"
#include "guarded.hpp"
#include "rpc_client.hpp"

namespace rheovane::cli {
namespace {

using nlohmann::json;

std::atomic<bool> interrupted{false};
extern "C" void on_interrupt(int) { interrupted = true; }

// "~1 min 20 s left" from the pace of the points done so far (nothing before the first).
std::string time_left(std::size_t done, std::size_t total, double elapsed_s) {
  if (done == 0 || done >= total) return "";
  const long left = std::lround(elapsed_s / static_cast<double>(done) * static_cast<double>(total - done));
  std::ostringstream os;
  os << "  ~";
  if (left >= 60) os << left / 60 << " min ";
  os << left % 60 << " s left";
  return os.str();
}

void print_progress(const json& status, bool tty, double elapsed_s) {
  const json progress = status.value("progress", json::object());
  const std::size_t done = progress.value("done", 0u), total = progress.value("total", 0u);
  std::string last = time_left(done, total, elapsed_s);
  const json run = status.value("run", json::object());
  if (run.contains("points") && !run["points"].empty()) {
    const json& p = run["points"].back();
    std::ostringstream os;
    os << "  f = " << p.value("frequency_hz", 0.0) << " Hz, omega = ";
    if (p.value("omega_rad_s", json()).is_number()) {
      os << p["omega_rad_s"].get<double>() << " rad/s";
    } else {
      os << "- (" << p.value("status", "no estimate") << ")";
    }
    last += os.str();
  }
  if (tty) {
    std::cerr << "\r" << progress_bar(done, total) << last << "          " << std::flush;
  } else {
    std::cerr << progress_bar(done, total) << last << "\n";
  }
}

// An adaptive sweep's verdict: why it stopped, and each target found (within its tolerance) or why not.
void print_adaptive(std::ostream& os, const json& a) {
  os << "adaptive: stopped (" << a.value("stopped", "?") << "): " << a.value("why", "") << "; " << a.value("points", 0)
     << " points, " << std::lround(a.value("rig_time_s", 0.0)) << " s of rig time\n";
  for (const auto& t : a.value("targets", json::array())) {
    os << "  " << t.value("target", "?") << "  " << t.value("status", "?");
    if (t.value("value_hz", json()).is_number()) {
      os << "  " << t["value_hz"].get<double>() << " +- " << t.value("error_hz", 0.0) << " Hz";
    }
    os << "  (tolerance " << t.value("tolerance_hz", 0.0) << " Hz)";
    if (t.contains("why")) os << ": " << t["why"].get<std::string>();
    os << "\n";
  }
}

// --tolerance-hz: "2" for every target, or "f1=2,f2=5".
double tolerance_number(const std::string& text, const std::string& spec) {
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) {
    throw std::invalid_argument("--tolerance-hz '" + spec + "': '" + text + "' is not a number of Hz (e.g. 2, or f1=2,f2=5)");
  }
  return v;
}

json parse_tolerance(const std::string& spec) {
  if (spec.find('=') == std::string::npos) return tolerance_number(spec, spec);
  json out = json::object();
  std::istringstream in(spec);
  for (std::string part; std::getline(in, part, ',');) {
    const auto eq = part.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("--tolerance-hz '" + spec + "': each part is target=Hz, e.g. f1=2,f2=5");
    out[part.substr(0, eq)] = tolerance_number(part.substr(eq + 1), spec);
  }
  return out;
}

json adaptive_params(const std::string& targets, const std::optional<std::string>& tolerance, std::optional<int> max_points,
                     std::optional<double> max_minutes) {
  json a = json::object();
  json list = json::array();
  std::istringstream in(targets);
  for (std::string t; std::getline(in, t, ',');) list.push_back(t);
  a["targets"] = list;  // the daemon says which names it knows
  if (tolerance) a["tolerance_hz"] = parse_tolerance(*tolerance);
  if (max_points) a["max_points"] = *max_points;
  if (max_minutes) a["max_minutes"] = *max_minutes;
  return a;
}

int run_sweep(GlobalOptions& g, json params, bool wait) {
  RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
  // Before the start, not after: a Ctrl-C while sweep.start is answered must abort the sweep it
  // started, not kill the CLI and leave the shaker running (found by e2e_cli_signals).
  if (wait) std::signal(SIGINT, on_interrupt);
  const json started = client.call("sweep.start", params);
  const std::string id = started.at("run_id");
  std::cerr << "sweep started: run " << id << ", " << started.value("points", 0) << " points, material "
            << started.value("material", "?") << " (" << started.value("material_from", "as given") << ")\n";
  if (const std::string note = started.value("note", ""); !note.empty()) std::cerr << "note: " << note << "\n";
  if (!wait) {
    std::cout << id << "\n";
    return exit_code::ok;
  }
  const bool tty = isatty(STDERR_FILENO) != 0;
  std::size_t shown = static_cast<std::size_t>(-1);
  bool abort_sent = false;
  json status;
  const auto started_at = std::chrono::steady_clock::now();
  auto last_shown = started_at;
  for (;;) {
    status = client.call("sweep.status");
    const json run = status.value("run", json::object());
    const std::size_t done = status.value("progress", json::object()).value("done", 0u);
    // On a terminal the line is redrawn every second too, so a slow point (the DEM rig) shows life.
    const auto now = std::chrono::steady_clock::now();
    if (done != shown || (tty && now - last_shown >= std::chrono::seconds(1))) {
      print_progress(status, tty, std::chrono::duration<double>(now - started_at).count());
      shown = done;
      last_shown = now;
    }
    if (run.value("id", "") == id && run.value("state", "running") != "running") break;
    if (interrupted && !abort_sent) {
      std::cerr << "\ninterrupted: aborting the sweep (the rig is switched off)...\n";
      try {
        client.call("sweep.abort");
      } catch (const RpcCallError&) {
        // Already finished between the status and the abort: fine.
      }
      abort_sent = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
  }
  if (tty) std::cerr << "\n";
  const json run = client.call("run.get", {{"id", id}});
  if (g.json_output) {
    std::cout << run.dump(2) << "\n";
  } else {
    print_run_header(std::cout, run);
    print_point_table(std::cout, run.value("points", json::array()));
    print_transitions(std::cout, run.value("transitions", json()));
    if (run.contains("adaptive")) print_adaptive(std::cout, run["adaptive"]);
  }
  return run.value("state", "") == "complete" ? exit_code::ok : exit_code::sweep_failed;
}

// pause, resume, reset: the rig state machine's operator requests (docs/SAFETY.md).
void add_supervision_commands(CLI::App& app, GlobalOptions& g, int& exit_code) {
  auto* pause = app.add_subcommand("pause", "pause the sweep at the end of the current point (--now: at once)");
  auto now = std::make_shared<bool>(false);
  pause->add_flag("--now", *now, "switch the shaker and the motor off at once; the point is redone on resume");
  pause->callback([now, &g, &exit_code] {
    exit_code = guarded([&] {
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      const json r = client.call("sweep.pause", {{"now", *now}});
      std::cout << "rig " << r.value("state", "?") << (*now ? ": outputs off, the point will be redone" : ": after this point")
                << "; 'rheovane resume' to go on\n";
      return exit_code::ok;
    });
  });
  auto* resume = app.add_subcommand("resume", "resume a paused sweep");
  resume->callback([&g, &exit_code] {
    exit_code = guarded([&] {
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      const json r = client.call("sweep.resume");
      std::cout << "rig " << r.value("state", "?") << "\n";
      return exit_code::ok;
    });
  });
  auto* reset = app.add_subcommand("reset", "clear a latched fault once the rig has been checked");
  reset->callback([&g, &exit_code] {
    exit_code = guarded([&] {
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      const json r = client.call("rig.reset");
      std::cout << "rig " << r.value("state", "?") << "\n";
      return exit_code::ok;
    });
  });
}

}  // namespace

std::vector<double> parse_frequency_spec(const std::string& spec) {
  const std::string form = "expected start:stop:step in Hz (e.g. 30:700:20) or a list (e.g. 30,50,70)";
  std::vector<double> parts;
  const char sep = spec.find(':') != std::string::npos ? ':' : ',';
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, sep)) {
    try {
      std::size_t used = 0;
      parts.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw std::invalid_argument("--freq '" + spec + "': '" + item + "' is not a number; " + form);
    }
  }
  if (parts.empty()) throw std::invalid_argument("--freq is empty; " + form);
  if (sep == ',') return parts;
  if (parts.size() != 3) throw std::invalid_argument("--freq '" + spec + "': " + form);
  return parts;  // start, stop, step: the daemon expands and validates them
}

// rheovane calibrate: the shaker's mm-per-Vpp table from the laser (calibration.start), waited for.
void add_calibrate_command(CLI::App& app, GlobalOptions& g, int& exit_code) {
  auto* cal = app.add_subcommand("calibrate", "measure the shaker's mm-per-Vpp table with the laser (vane off) and write "
                                              "it to the configured calibration file");
  auto freq = std::make_shared<std::string>("50:800:50");
  auto amplitude = std::make_shared<double>(0.01);
  auto dwell = std::make_shared<double>(1.0);
  auto settle = std::make_shared<double>(0.5);
  auto repeats = std::make_shared<int>(3);
  cal->add_option("--freq", *freq, "start:stop:step in Hz or a comma-separated list (default 50:800:50)");
  cal->add_option("--amplitude-mm", *amplitude, "commanded amplitude through the current table, mm (default 0.01)");
  cal->add_option("--dwell", *dwell, "acquisition per point, s");
  cal->add_option("--settle", *settle, "wait before each acquisition, s");
  cal->add_option("--repeats", *repeats, "passes; the table's uncertainty is their standard error");
  cal->callback([=, &g, &exit_code] {
    exit_code = guarded([&] {
      json params = {{"amplitude_mm", *amplitude}, {"dwell_s", *dwell}, {"settle_s", *settle}, {"repeats", *repeats}};
      const auto f = parse_frequency_spec(*freq);
      if (freq->find(':') != std::string::npos) {
        params["start_hz"] = f[0];
        params["stop_hz"] = f[1];
        params["step_hz"] = f[2];
      } else {
        params["frequencies_hz"] = f;
      }
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      const json started = client.call("calibration.start", params);
      std::cerr << "calibration started: run " << started.value("run_id", "?") << ", " << started.value("points", 0)
                << " points, driven by " << started.value("driving_table", "?") << "; writes "
                << started.value("file", "?") << "\n";
      json st;
      for (;;) {
        st = client.call("calibration.status");
        if (st.value("run_id", "") == started.value("run_id", "") && st.value("state", "running") != "running") break;
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
      if (g.json_output) {
        std::cout << st.dump(2) << "\n";
      } else if (st.value("state", "") == "complete") {
        std::cout << "shaker calibration " << st.value("date", "") << " -> " << st.value("file", "") << "\n"
                  << "  f (Hz)     mm/Vpp       +-\n";
        for (const auto& row : st.value("points", json::array())) {
          std::cout << "  " << row[0].get<double>() << "  " << row[1].get<double>() << "  " << row[2].get<double>() << "\n";
        }
        std::cout << st.value("note", "") << "\n";
      } else {
        std::cerr << "calibration " << st.value("state", "?") << ": " << st.value("message", "") << "\n";
      }
      return st.value("state", "") == "complete" ? exit_code::ok : exit_code::sweep_failed;
    });
  });
}

std::function<json()> add_sweep_options(CLI::App* sweep, bool required) {
  auto material = std::make_shared<std::optional<std::string>>();
  auto amplitude = std::make_shared<std::optional<double>>();
  auto freq = std::make_shared<std::string>();
  auto dwell = std::make_shared<double>(2.0);
  auto settle = std::make_shared<std::optional<double>>();
  auto repeats = std::make_shared<int>(1);
  auto motor_v = std::make_shared<double>(3.0);
  sweep->add_option("--material", *material,
                    "steel, glass or delrin: what the rig holds (default: the emulated rig's own; on hardware, steel)")
      ->check(CLI::IsMember({"steel", "glass", "delrin"}));
  auto* a = sweep->add_option("--amplitude-mm", *amplitude, "shaker amplitude A, mm")->default_str("");
  auto* f = sweep->add_option("--freq", *freq,
                              "start:stop:step in Hz (upwards or downwards, e.g. 30:700:20 or 700:30:20), or a comma-separated list");
  if (required) {
    a->required();
    f->required();
  }
  auto adaptive = std::make_shared<std::optional<std::string>>();
  auto tolerance = std::make_shared<std::optional<std::string>>();
  auto max_points = std::make_shared<std::optional<int>>();
  auto max_minutes = std::make_shared<std::optional<double>>();
  sweep->add_option("--adaptive", *adaptive,
                    "find these transitions with as few points as possible (f1, f_max, f2; e.g. f1,f2): the frequencies "
                    "are a coarse pass (start:stop alone gives it 8 points), then points go where they most reduce the errors");
  sweep->add_option("--tolerance-hz", *tolerance, "adaptive: the error to reach, Hz (2, or per target: f1=2,f2=5)");
  sweep->add_option("--max-points", *max_points, "adaptive: stop after this many points (default 60)");
  sweep->add_option("--max-minutes", *max_minutes, "adaptive: stop before this much rig time (settle + dwell), min");
  sweep->add_option("--dwell", *dwell, "acquisition time per point, s");
  sweep->add_option("--settle", *settle, "wait before each acquisition, s (default: the daemon's)");
  sweep->add_option("--repeats", *repeats, "passes over the frequencies");
  sweep->add_option("--motor-voltage", *motor_v, "vane motor voltage, V");
  return [=] {
    if (freq->empty()) throw std::invalid_argument("--freq is required: start:stop:step in Hz (e.g. 30:700:20) or a list (e.g. 30,50,70)");
    json params = {{"dwell_s", *dwell}, {"repeats", *repeats}, {"motor_voltage_v", *motor_v}};
    if (*amplitude) params["amplitude_mm"] = **amplitude;
    if (*material) params["material"] = **material;
    if (*settle) params["settle_s"] = **settle;
    if (!*adaptive && (*tolerance || *max_points || *max_minutes)) {
      throw std::invalid_argument("--tolerance-hz, --max-points and --max-minutes go with --adaptive TARGETS (e.g. --adaptive f1,f2)");
    }
    if (*adaptive) {
      params["adaptive"] = adaptive_params(**adaptive, *tolerance, *max_points, *max_minutes);
      if (*repeats == 1) params.erase("repeats");  // it repeats points itself; another count is the daemon's to refuse
    }
    const bool range_only = *adaptive && std::count(freq->begin(), freq->end(), ':') == 1;
    const auto fs = range_only ? parse_frequency_spec(*freq + ":1") : parse_frequency_spec(*freq);
    if (range_only) {
      params["start_hz"] = fs[0];
      params["stop_hz"] = fs[1];
    } else if (freq->find(':') != std::string::npos) {
      params["start_hz"] = fs[0];
      params["stop_hz"] = fs[1];
      params["step_hz"] = fs[2];
    } else {
      params["frequencies_hz"] = fs;
    }
    return params;
  };
}

void add_daemon_commands(CLI::App& app, GlobalOptions& g, int& exit_code) {
  add_calibrate_command(app, g, exit_code);
  auto* sweep = app.add_subcommand("sweep", "run a frequency sweep at fixed amplitude and show its results");
  const auto sweep_params = add_sweep_options(sweep, true);
  auto no_wait = std::make_shared<bool>(false);
  sweep->add_flag("--no-wait", *no_wait, "print the run id and return once the sweep has started");
  sweep->callback([=, &g, &exit_code] {
    exit_code = guarded([&] { return run_sweep(g, sweep_params(), !*no_wait); });
  });

  auto* status = app.add_subcommand("status", "show the daemon's rig and sweep state");
  status->callback([&g, &exit_code] {
    exit_code = guarded([&] {
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      const json rig = client.call("rig.status");
      const json sweep_state = client.call("sweep.status");
      if (g.json_output) {
        std::cout << json{{"rig", rig}, {"sweep", sweep_state}}.dump(2) << "\n";
        return exit_code::ok;
      }
      std::cout << "rheovaned at " << g.url << ": " << rig.value("description", "") << "\n";
      std::cout << "  rig     " << rig.value("state", "?") << "  (" << rig.value("reason", "") << ")\n";
      if (rig.value("fault", json()).is_object()) {
        std::cout << "  FAULT   " << rig["fault"].value("interlock", "") << ": " << rig["fault"].value("detail", "")
                  << "\n          check the rig, then 'rheovane reset'\n";
      }
      const json sh = rig.value("shaker", json::object()), mo = rig.value("motor", json::object());
      std::cout << "  shaker  " << (sh.value("output_on", false) ? "ON " : "off") << "  f = " << sh.value("frequency_hz", 0.0)
                << " Hz, A = " << sh.value("amplitude_mm", 0.0) << " mm   (" << sh.value("endpoint", "") << ")\n";
      std::cout << "  motor   " << (mo.value("output_on", false) ? "ON " : "off") << "  " << mo.value("voltage_v", 0.0)
                << " V, " << mo.value("current_a", 0.0) << " A   (" << mo.value("endpoint", "") << ")\n";
      std::cout << "  sweep   " << sweep_state.value("state", "") << "\n";
      if (sweep_state.contains("run")) {
        const json& r = sweep_state["run"];
        const json p = sweep_state.value("progress", json::object());
        std::cout << "  last run " << r.value("id", "") << " [" << r.value("state", "") << "] "
                  << p.value("done", 0) << "/" << p.value("total", 0) << " points\n";
      }
      return exit_code::ok;
    });
  });

  auto* runs = app.add_subcommand("runs", "list the stored runs");
  runs->callback([&g, &exit_code] {
    exit_code = guarded([&] {
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      const json list = client.call("run.list");
      if (g.json_output) {
        std::cout << list.dump(2) << "\n";
        return exit_code::ok;
      }
      char line[200];
      std::snprintf(line, sizeof line, "%-28s %-11s %-7s %8s %7s %9s %9s  %s\n", "id", "state", "material", "A [mm]",
                    "points", "f1 [Hz]", "f2 [Hz]", "started");
      std::cout << line;
      for (const auto& r : list.value("runs", json::array())) {
        const json t = r.value("transitions", json::object());
        auto num = [](const json& v) {
          if (!v.is_number()) return std::string("-");
          char b[32];
          std::snprintf(b, sizeof b, "%.1f", v.get<double>());
          return std::string(b);
        };
        std::snprintf(line, sizeof line, "%-28s %-11s %-7s %8.4f %7d %9s %9s  %s\n", r.value("id", "").c_str(),
                      r.value("state", "").c_str(), r.value("material", "").c_str(), r.value("amplitude_mm", 0.0),
                      r.value("points_done", 0), num(t.value("f1_hz", json())).c_str(), num(t.value("f2_hz", json())).c_str(),
                      r.value("start_time", "").c_str());
        std::cout << line;
        // The daemon died during this run: say why, under it (the guard's line, or that none is known).
        if (r.value("state", "") == "interrupted") std::cout << "    interrupted: " << r.value("message", "") << "\n";
      }
      return exit_code::ok;
    });
  });

  auto* show = app.add_subcommand("show", "show one run: metadata, points, transitions");
  auto run_id = std::make_shared<std::string>();
  show->add_option("RUN", *run_id, "run id (from 'rheovane runs')")->required();
  show->callback([run_id, &g, &exit_code] {
    exit_code = guarded([&] {
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      const json run = client.call("run.get", {{"id", *run_id}});
      if (g.json_output) {
        std::cout << run.dump(2) << "\n";
        return exit_code::ok;
      }
      print_run_header(std::cout, run);
      print_point_table(std::cout, run.value("points", json::array()));
      print_transitions(std::cout, run.value("transitions", json()));
      return exit_code::ok;
    });
  });

  add_supervision_commands(app, g, exit_code);

  auto* abort = app.add_subcommand("abort", "abort the running sweep (shaker and motor off)");
  abort->callback([&g, &exit_code] {
    exit_code = guarded([&] {
      RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
      client.call("sweep.abort");
      std::cout << "abort requested\n";
      return exit_code::ok;
    });
  });
}

}  // namespace rheovane::cli
