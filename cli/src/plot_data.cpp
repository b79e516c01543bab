#include "plot_data.hpp"

#include <cmath>
#include <cstdio>

#include "h5_file.hpp"

namespace rheovane::cli::plot {
namespace {

std::string point_path(int index) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "/entry/points/point_%03d", index);
  return buf;
}

std::optional<double> scalar(const H5File& f, const std::string& p) {
  if (!f.exists(p)) return std::nullopt;
  const auto v = f.read<double>(p, H5T_NATIVE_DOUBLE);
  if (v.empty() || !std::isfinite(v[0])) return std::nullopt;
  return v[0];
}

}  // namespace

const Series* SimSeries::find(const std::string& name) const {
  for (const auto& c : columns)
    if (c.name == name) return &c;
  return nullptr;
}

bool is_sim_output(const std::string& path) {
  const H5File f(path);
  return f.exists("/entry/program_name") && f.exists("/entry/data/time") && !f.exists("/entry/points");
}

std::vector<int> run_points(const std::string& path) {
  const H5File f(path);
  std::vector<int> out;
  for (const auto& n : f.children("/entry/points")) {
    int i = 0;
    if (std::sscanf(n.c_str(), "point_%d", &i) == 1) out.push_back(i);
  }
  std::sort(out.begin(), out.end());
  return out;
}

SweepCurve read_sweep(const std::string& path) {
  const H5File f(path);
  SweepCurve c;
  c.frequency_hz = f.read<double>("/entry/data/frequency", H5T_NATIVE_DOUBLE);
  c.omega = f.read<double>("/entry/data/omega", H5T_NATIVE_DOUBLE);
  c.omega_err = f.read<double>("/entry/data/omega_errors", H5T_NATIVE_DOUBLE);
  if (f.exists("/entry/data/regime")) c.regime = f.read_strings("/entry/data/regime");
  if (c.omega.size() != c.frequency_hz.size() || c.omega_err.size() != c.frequency_hz.size()) {
    throw H5Error(path + ": /entry/data arrays differ in length");
  }
  c.regime.resize(c.frequency_hz.size());
  c.amplitude_mm = f.attr_double("/entry", "amplitude_mm").value_or(0.0);
  char label[160];
  std::snprintf(label, sizeof label, "%s, A = %.3g mm", f.attr_string("/entry", "material").value_or("?").c_str(),
                c.amplitude_mm);
  c.label = label;
  c.f1_hz = scalar(f, "/entry/transitions/f1");
  c.f1_err_hz = scalar(f, "/entry/transitions/f1_error");
  c.f_max_hz = scalar(f, "/entry/transitions/f_max");
  c.f2_hz = scalar(f, "/entry/transitions/f2");
  c.f2_err_hz = scalar(f, "/entry/transitions/f2_error");
  c.f1_theory_hz = scalar(f, "/entry/transitions/f1_theory");
  return c;
}

PointSpectrum read_spectrum(const std::string& path, int point) {
  const H5File f(path);
  const std::string g = point_path(point);
  if (!f.exists(g)) throw H5Error(path + ": no point " + std::to_string(point) + " (" + g + ")");
  PointSpectrum s;
  s.frequency_hz = f.read<double>(g + "/spectrum/frequency", H5T_NATIVE_DOUBLE);
  s.power = f.read<double>(g + "/spectrum/power", H5T_NATIVE_DOUBLE);
  s.drive_hz = f.attr_double(g, "frequency_hz").value_or(0.0);
  s.regime = f.attr_string(g, "regime").value_or("");
  return s;
}

Series read_point_log(const std::string& path, int point, const std::string& log) {
  const H5File f(path);
  const std::string g = point_path(point) + "/" + log;
  if (!f.exists(g)) throw H5Error(path + ": no " + log + " of point " + std::to_string(point) + " (" + g + ")");
  Series s;
  s.name = log;
  s.t = f.read<double>(g + "/time", H5T_NATIVE_DOUBLE);
  s.v = f.read<double>(g + "/value", H5T_NATIVE_DOUBLE);
  if (f.exists(g + "/valid")) {
    const auto valid = f.read<std::uint8_t>(g + "/valid", H5T_NATIVE_UINT8);
    Series kept{s.name, s.units, {}, {}};
    for (std::size_t i = 0; i < s.t.size() && i < s.v.size(); ++i) {
      if (i >= valid.size() || valid[i]) {
        kept.t.push_back(s.t[i]);
        kept.v.push_back(s.v[i]);
      }
    }
    s = std::move(kept);
  }
  s.units = f.attr_string(g + "/value", "units").value_or(log == "theta" ? "rad" : "m");
  return s;
}

SimSeries read_sim(const std::string& path) {
  const H5File f(path);
  SimSeries s;
  const auto t = f.read<double>("/entry/data/time", H5T_NATIVE_DOUBLE);
  for (const auto& name : f.children("/entry/data")) {
    if (name == "time") continue;
    Series c;
    c.name = name;
    c.units = f.attr_string("/entry/data/" + name, "units").value_or("");
    c.t = t;
    c.v = f.read<double>("/entry/data/" + name, H5T_NATIVE_DOUBLE);
    if (c.v.size() == c.t.size()) s.columns.push_back(std::move(c));
  }
  return s;
}

}  // namespace rheovane::cli::plot
