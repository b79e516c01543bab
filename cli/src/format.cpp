#include "format.hpp"

#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>

namespace rheovane::cli {
namespace {

using nlohmann::json;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string num_or_dash(const json& v, const char* f) { return v.is_number() ? fmt(f, v.get<double>()) : "-"; }

}  // namespace

void print_point_table(std::ostream& os, const json& points) {
  char line[160];
  std::snprintf(line, sizeof line, "%5s %5s %10s %12s %12s  %-11s %s\n", "#", "rep", "f [Hz]", "omega[rad/s]", "+/- err",
                "regime", "status");
  os << line;
  for (const auto& p : points) {
    // A stalled vane (omega within twice its error of 0; often exactly 0 +/- 0 from an encoder
    // that never changed count) says "stalled", not a number that looks measured.
    // Run files do not keep the flag: the analysis's own test, |omega| <= 2 err, from what they keep.
    const json w = p.value("omega_rad_s", json()), e = p.value("omega_err_rad_s", json());
    const bool computed = w.is_number() && e.is_number() && std::fabs(w.get<double>()) <= 2.0 * e.get<double>();
    const bool stalled = w.is_number() && p.value("stalled", computed);
    const std::string omega = stalled ? "stalled" : num_or_dash(p.value("omega_rad_s", json()), "%.5f");
    const std::string err = stalled ? "-" : num_or_dash(p.value("omega_err_rad_s", json()), "%.5f");
    std::snprintf(line, sizeof line, "%5d %5d %10.2f %12s %12s  %-11s %s\n", p.value("index", 0), p.value("repeat", 0),
                  p.value("frequency_hz", 0.0), omega.c_str(), err.c_str(), p.value("regime", "").c_str(),
                  p.value("status", "").c_str());
    os << line;
  }
}

void print_transitions(std::ostream& os, const json& t) {
  if (t.is_null()) return;
  const std::string theory = num_or_dash(t.value("f1_theory_hz", json()), "%.1f");
  if (!t.value("moving", true) && t.value("f1_hz", json()).is_null()) {
    os << "no transition: the vane never moved significantly (" << t.value("note", "") << ")\n";
    os << "f1 theory sqrt(g/A)/2pi = " << theory << " Hz\n";
    return;
  }
  os << "f1    = " << num_or_dash(t.value("f1_hz", json()), "%.1f") << " +/- "
     << num_or_dash(t.value("f1_err_hz", json()), "%.1f") << " Hz   (theory sqrt(g/A)/2pi = " << theory << " Hz)\n";
  os << "f_max = " << num_or_dash(t.value("f_max_hz", json()), "%.1f") << " Hz, omega_max = "
     << num_or_dash(t.value("omega_max_rad_s", json()), "%.4f") << " rad/s\n";
  os << "f2    = " << num_or_dash(t.value("f2_hz", json()), "%.1f") << " +/- "
     << num_or_dash(t.value("f2_err_hz", json()), "%.1f") << " Hz\n";
  const std::string note = t.value("note", "");
  if (!note.empty()) os << "note: " << note << "\n";
}

void print_run_header(std::ostream& os, const json& run) {
  const json plan = run.value("plan", json::object());
  os << "run " << run.value("id", "") << "  [" << run.value("state", "") << "]\n";
  os << "  material " << plan.value("material", run.value("material", "")) << ", A = "
     << fmt("%.4f", plan.value("amplitude_mm", run.value("amplitude_mm", 0.0))) << " mm, dwell "
     << fmt("%.2f", plan.value("dwell_s", 0.0)) << " s, settle " << fmt("%.2f", plan.value("settle_s", 0.0)) << " s\n";
  os << "  scene " << run.value("scene", "") << "\n";
  os << "  started " << run.value("start_time", "") << ", ended " << run.value("end_time", "") << ", asked by "
     << run.value("requested_by", "") << " over " << run.value("requested_via", "") << "\n";
  const std::string msg = run.value("message", "");
  if (!msg.empty()) os << "  message: " << msg << "\n";
  const std::string file = run.value("file", "");
  if (!file.empty()) os << "  file " << file << "\n";
}

std::string progress_bar(std::size_t done, std::size_t total, int width) {
  const int filled = total ? static_cast<int>(static_cast<double>(width) * static_cast<double>(done) / static_cast<double>(total)) : 0;
  return "[" + std::string(static_cast<std::size_t>(filled), '#') + std::string(static_cast<std::size_t>(width - filled), '.') +
         "] " + std::to_string(done) + "/" + std::to_string(total);
}

}  // namespace rheovane::cli
