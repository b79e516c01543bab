#include "watch_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "exit_codes.hpp"
#include "ws_client.hpp"

namespace rheovane::cli {
namespace {

using nlohmann::json;

std::atomic<bool> stop_requested{false};
extern "C" void on_watch_interrupt(int) { stop_requested = true; }

std::string num(const json& v, int precision, const char* unit = "") {
  if (!v.is_number()) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f%s", precision, v.get<double>(), unit);
  return buf;
}

// An error bar: two significant figures, whatever its size.
std::string err(const json& v) {
  if (!v.is_number()) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2g", v.get<double>());
  return buf;
}

// The three strongest bins of a spectrum (above 1 Hz), as "f (power)".
std::string top_lines(const json& p) {
  const auto& f = p.at("frequency_hz");
  const auto& w = p.at("power_mm2_per_hz");
  std::vector<std::pair<double, double>> bins;
  for (std::size_t i = 0; i < f.size() && i < w.size(); ++i) {
    if (f[i].get<double>() > 1.0) bins.emplace_back(w[i].get<double>(), f[i].get<double>());
  }
  std::partial_sort(bins.begin(), bins.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(3, bins.size())),
                    bins.end(), std::greater<>());
  std::ostringstream os;
  for (std::size_t i = 0; i < std::min<std::size_t>(3, bins.size()); ++i) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s%.1f Hz (%.2g)", i ? ", " : "", bins[i].second, bins[i].first);
    os << buf;
  }
  return os.str();
}

class View {
 public:
  explicit View(bool tty) : tty_(tty) {}

  void show(const json& n) {
    const std::string method = n.value("method", "");
    const json& p = n.contains("params") ? n["params"] : json::object();
    if (p.contains("seq") && p["seq"].is_number_unsigned()) {
      const auto seq = p["seq"].get<std::uint64_t>();
      if (last_seq_ && seq != last_seq_ + 1) gaps_ += seq - last_seq_ - 1;
      last_seq_ = seq;
    }
    if (method == "live.omega") {
      std::ostringstream os;
      os << "point " << p.value("point", -1) << "  f " << num(p.value("f_hz", json()), 1, " Hz") << "  "
         << p.value("phase", "") << "  omega " << num(p.value("omega_rad_s", json()), 4, " rad/s");
      if (p.contains("stderr_rad_s")) os << " +/- " << err(p["stderr_rad_s"]);
      if (p.contains("stationary")) os << (p["stationary"].get<bool>() ? "  stationary" : "  settling");
      os << "  t " << num(p.value("t_s", json()), 2, " s");
      status_line(os.str());
    } else if (method == "live.spectrum") {
      status_line("point " + std::to_string(p.value("point", -1)) + "  dZ spectrum, " +
                  std::to_string(p.value("segments", 0)) + " segments: " + top_lines(p));
    } else if (method == "live.point") {
      const json& pt = p.value("point", json::object());
      const json acq = pt.value("acquisition", json::object());
      line("point " + std::to_string(pt.value("index", -1)) + "  f " + num(pt.value("frequency_hz", json()), 1, " Hz") +
           "  omega " + num(pt.value("omega_rad_s", json()), 4) + " +/- " + err(pt.value("omega_err_rad_s", json())) +
           " rad/s  " + pt.value("regime", "") + "  settled in " + num(acq.value("settle_s", json()), 2, " s") +
           "  drive phase " + num(acq.value("drive_phase_rad", json()), 2, " rad") + "  [" + pt.value("status", "") + "]");
    } else if (method == "live.sweep") {
      const json& t = p.value("transitions", json::object());
      line("sweep " + std::to_string(p.value("done", 0)) + "/" + std::to_string(p.value("total", 0)) + "  f1 " +
           num(t.value("f1_hz", json()), 1, " Hz") + " (theory " + num(t.value("f1_theory_hz", json()), 1, " Hz") +
           ")  f_max " + num(t.value("f_max_hz", json()), 1, " Hz") + "  f2 " + num(t.value("f2_hz", json()), 1, " Hz"));
    } else if (method == "sweep.finished") {
      line("sweep finished: " + p.value("state", std::string("?")));
    } else if (method == "rig.state") {
      line("rig " + p.value("previous", std::string("?")) + " -> " + p.value("state", std::string("?")) + ": " +
           p.value("reason", std::string()));
    } else if (method == "sweep.retry") {
      line("retry " + std::to_string(p.value("attempt", 0)) + " of " + std::to_string(p.value("of", 0)) + " at point " +
           std::to_string(p.value("point", -1)) + ": " + p.value("error", std::string()));
    }
  }
  void end() {
    if (tty_ && !status_.empty()) std::cout << "\n";
    if (gaps_) std::cout << "(" << gaps_ << " notifications missed: the daemon's queue for this client overflowed)\n";
    std::cout.flush();
  }

 private:
  void status_line(const std::string& s) {
    if (!tty_) return line(s);
    status_ = s;
    std::cout << "\r\033[K" << s << std::flush;
  }
  void line(const std::string& s) {
    if (tty_ && !status_.empty()) std::cout << "\r\033[K";
    std::cout << s << "\n";
    if (tty_ && !status_.empty()) std::cout << status_;
    std::cout.flush();
  }

  bool tty_;
  std::string status_;
  std::uint64_t last_seq_ = 0, gaps_ = 0;
};

}  // namespace

void add_watch_command(CLI::App& app, GlobalOptions& g, int& exit_code) {
  auto* cmd = app.add_subcommand("watch", "live view of the running sweep: omega, spectra, regimes, f1/f2");
  struct Options {
    std::vector<std::string> streams;
    double rate_hz = 4.0;
    long count = 0;
    double duration_s = 0.0;
    bool until_finished = false;
  };
  auto o = std::make_shared<Options>();
  cmd->add_option("--streams", o->streams, "omega, spectrum, point, sweep (default all)")->delimiter(',');
  cmd->add_option("--rate", o->rate_hz, "most omega/spectrum updates per second")->check(CLI::Range(0.01, 1000.0));
  cmd->add_option("--count", o->count, "exit after this many live notifications")->check(CLI::PositiveNumber);
  cmd->add_option("--duration", o->duration_s, "exit after this many seconds")->check(CLI::PositiveNumber);
  cmd->add_flag("--until-finished", o->until_finished, "exit when the sweep finishes");
  cmd->callback([&g, &exit_code, o] {
    try {
      WsClient ws(g.url, std::chrono::milliseconds(g.timeout_ms));
      json params = {{"rate_hz", o->rate_hz}};
      if (!o->streams.empty()) params["streams"] = o->streams;
      const json sub = ws.call("live.subscribe", params);
      // Subscribed first, then asked: a sweep that ends in between is still seen finishing.
      if (o->until_finished) {
        const json st = ws.call("sweep.status");
        if (st.value("state", "") != "running") {
          const json last = st.value("run", json::object());
          std::cerr << "rheovane watch: no sweep is running"
                    << (last.contains("id") ? " (the last run, " + last.value("id", "") + ", ended " + last.value("state", "?") + ")"
                                            : std::string())
                    << "; waiting for the next one to start and finish (Ctrl-C to stop)\n";
        }
      }
      if (!g.json_output) {
        std::cout << "watching " << sub.value("streams", json::array()).dump() << " at <= " << o->rate_hz
                  << " Hz (Ctrl-C to stop)\n";
      }
      stop_requested = false;
      std::signal(SIGINT, on_watch_interrupt);
      View view(::isatty(STDOUT_FILENO) && !g.json_output);
      const auto start = std::chrono::steady_clock::now();
      long seen = 0;
      while (!stop_requested) {
        if (o->duration_s > 0 &&
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= o->duration_s) {
          break;
        }
        const auto n = ws.read(std::chrono::milliseconds(200));
        if (!n) continue;
        const std::string method = n->value("method", "");
        const bool live = method.rfind("live.", 0) == 0;
        if (!live && method != "sweep.finished" && method != "rig.state" && method != "sweep.retry") continue;
        if (g.json_output) {
          std::cout << n->dump() << "\n" << std::flush;
        } else {
          view.show(*n);
        }
        if (live && o->count > 0 && ++seen >= o->count) break;
        if (method == "sweep.finished" && o->until_finished) break;
      }
      std::signal(SIGINT, SIG_DFL);
      if (!g.json_output) view.end();
      try {
        ws.call("live.unsubscribe");
      } catch (const std::exception&) {
        // the daemon may be gone; the subscription goes with the session anyway
      }
      ws.close();
      exit_code = exit_code::ok;
    } catch (const RpcCallError& e) {
      std::cerr << "rheovane: the daemon refused: " << e.what() << " (code " << e.code() << ")\n";
      exit_code = e.code() == -32602 || e.code() == -32600 ? exit_code::usage : exit_code::daemon_error;
    } catch (const ConnectionError& e) {
      std::cerr << "rheovane: " << e.what() << "\n";
      exit_code = exit_code::unreachable;
    }
  });
}

}  // namespace rheovane::cli
