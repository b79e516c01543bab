#include "analyze_command.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "exit_codes.hpp"
#include "guarded.hpp"
#include "h5_file.hpp"
#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/peaks.hpp"
#include "rheovane/analysis/transitions.hpp"
#include "rheovane/analysis/welch.hpp"

namespace rheovane::cli {
namespace {

namespace an = rheovane::analysis;

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// ------------------------------------------------------------------------------------- CSV

using Table = std::vector<std::vector<double>>;  // columns

// Numbers separated by commas, semicolons, tabs or spaces; '#' starts a comment; a first line
// that does not parse as numbers is a header. Empty fields and "nan" read as NaN.
Table read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open " + path);
  Table cols;
  std::string line;
  std::size_t lineno = 0, rows = 0;
  bool first_data = true;
  while (std::getline(in, line)) {
    ++lineno;
    if (auto h = line.find('#'); h != std::string::npos) line.erase(h);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t,;") == std::string::npos) continue;
    std::vector<double> vals;
    bool numeric = true;
    const bool has_delim = line.find_first_of(",;\t") != std::string::npos;
    std::string field;
    std::vector<std::string> fields;
    if (has_delim) {
      std::string cur;
      for (char c : line) {
        if (c == ',' || c == ';' || c == '\t') {
          fields.push_back(cur);
          cur.clear();
        } else {
          cur += c;
        }
      }
      fields.push_back(cur);
    } else {
      std::istringstream ss(line);
      while (ss >> field) fields.push_back(field);
    }
    for (auto& f : fields) {
      const auto b = f.find_first_not_of(" \t"), e = f.find_last_not_of(" \t");
      const std::string s = b == std::string::npos ? "" : f.substr(b, e - b + 1);
      if (s.empty()) {
        vals.push_back(std::numeric_limits<double>::quiet_NaN());
        continue;
      }
      char* end = nullptr;
      const double v = std::strtod(s.c_str(), &end);
      if (end == s.c_str() || *end != '\0') {
        numeric = false;
        break;
      }
      vals.push_back(v);
    }
    if (!numeric) {
      if (first_data && rows == 0) {
        first_data = false;  // header
        continue;
      }
      throw InputError(path + ":" + std::to_string(lineno) + ": not a number in '" + line + "'");
    }
    first_data = false;
    if (cols.empty()) cols.resize(vals.size());
    if (vals.size() < cols.size()) vals.resize(cols.size(), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t c = 0; c < cols.size(); ++c) cols[c].push_back(vals[c]);
    ++rows;
  }
  if (rows == 0) throw InputError(path + ": no data rows");
  return cols;
}

// ------------------------------------------------------------------------------------ HDF5

std::string point_group(int index) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "/entry/points/point_%03d", index);
  return buf;
}

an::Series read_log(const H5File& f, const std::string& group) {
  an::Series s;
  s.t = f.read<double>(group + "/time", H5T_NATIVE_DOUBLE);
  s.v = f.read<double>(group + "/value", H5T_NATIVE_DOUBLE);
  if (s.t.size() != s.v.size()) throw InputError(group + ": time and value differ in length");
  if (f.exists(group + "/valid")) {
    s.valid = f.read<std::uint8_t>(group + "/valid", H5T_NATIVE_UINT8);
    if (s.valid.size() != s.t.size()) s.valid.clear();
  }
  return s;
}

// The points of a run file, in index order.
std::vector<int> point_indices(const H5File& f) {
  std::vector<int> idx;
  for (const auto& n : f.children("/entry/points")) {
    int i = 0;
    if (std::sscanf(n.c_str(), "point_%d", &i) == 1) idx.push_back(i);
  }
  std::sort(idx.begin(), idx.end());
  return idx;
}

// ---------------------------------------------------------------------------------- output

std::string num(double v) {
  if (std::isnan(v)) return "nan";
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// A result table: printed as CSV (a header line, then rows), or under --json as an array of
// objects keyed by the header. A cell is a number, a string or null (empty in CSV).
struct Rows {
  std::vector<std::string> header;
  std::vector<std::vector<nlohmann::json>> rows;

  void add(std::vector<nlohmann::json> row) { rows.push_back(std::move(row)); }
  void print(std::ostream& out, bool as_json) const {
    if (as_json) {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& r : rows) {
        nlohmann::json o = nlohmann::json::object();
        for (std::size_t c = 0; c < header.size() && c < r.size(); ++c) o[header[c]] = r[c];
        a.push_back(std::move(o));
      }
      out << a.dump(2) << '\n';
      return;
    }
    for (std::size_t c = 0; c < header.size(); ++c) out << (c ? "," : "") << header[c];
    out << '\n';
    for (const auto& r : rows) {
      for (std::size_t c = 0; c < r.size(); ++c) {
        if (c) out << ',';
        const nlohmann::json& v = r[c];
        if (v.is_number_float()) out << num(v.get<double>());
        else if (v.is_number()) out << v.dump();
        else if (v.is_boolean()) out << (v.get<bool>() ? 1 : 0);
        else if (v.is_string()) out << (v.get<std::string>().find_first_of(",\"\n") == std::string::npos ? v.get<std::string>() : quoted(v.get<std::string>()));
      }
      out << '\n';
    }
  }
};

nlohmann::json cell(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
nlohmann::json cell(const std::optional<double>& v) { return v ? cell(*v) : nlohmann::json(nullptr); }

// ------------------------------------------------------------------------ hard input checks

// Time stamps must be finite and strictly increasing: duplicates or a reversed file would give
// a wrong slope or spectrum that looks fine.
void require_increasing_times(const an::Series& s, const std::string& file) {
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    if (!std::isfinite(s.t[i])) throw InputError(file + ": data row " + std::to_string(i + 1) + " has no finite time stamp");
    if (i > 0 && !(s.t[i] > s.t[i - 1])) {
      throw InputError(file + ": data row " + std::to_string(i + 1) + " has t = " + num(s.t[i]) + " s after " + num(s.t[i - 1]) +
                       " s: time stamps must increase (a duplicated, merged or reversed file?)");
    }
  }
}

// Values whose squares overflow a double would give inf powers and errors that look like
// results: refused, with what to do.
void require_squarable(const an::Series& s, const std::string& file, const char* remedy) {
  double worst = 0.0;
  for (double v : s.v)
    if (std::isfinite(v)) worst = std::max(worst, std::fabs(v));
  if (worst > 1e150) {
    throw InputError(file + ": values up to " + num(worst) + " overflow when squared; " + remedy);
  }
}

std::size_t finite_count(const an::Series& s) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < s.v.size(); ++i) n += std::isfinite(s.v[i]) && (s.valid.empty() || s.valid[i]) ? 1 : 0;
  return n;
}

// -------------------------------------------------------------------------------- commands

struct Common {
  std::string file;
  std::optional<int> point;
  const bool* json_own = nullptr;     // analyze's --json
  const bool* json_global = nullptr;  // rheovane --json
  [[nodiscard]] bool as_json() const { return (json_own && *json_own) || (json_global && *json_global); }
};

struct OmegaArgs : Common {
  std::string wrap = "0";
  double stall = 0.0;
  std::optional<double> instantaneous_s;
  std::size_t min_blocks = 8;
};

struct PsdArgs : Common {
  std::optional<double> fs;
  std::size_t nperseg = 1024;  // as rheovaned stores ([sweep] psd_nperseg)
  std::optional<std::size_t> noverlap;
  std::string window = "hann", detrend = "constant", scaling = "density";
  std::optional<double> scale;
  std::optional<double> peaks_hz;
  int harmonics = 4;
};

struct TransitionArgs : Common {
  double onset = 0.1, recovery = 0.5, significance = 3.0;
  std::optional<double> amplitude_mm;
  double g = 9.81;
  bool classify = false;
};

double parse_wrap(const std::string& s) {
  std::string t;
  for (char c : s)
    if (c != ' ') t += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (t == "2pi" || t == "tau") return 2.0 * std::numbers::pi;
  if (t == "pi") return std::numbers::pi;
  if (t == "360") return 360.0;
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end == t.c_str() || *end != '\0' || v < 0.0) throw std::invalid_argument("--wrap: expected a period in rad (e.g. 2pi), got '" + s + "'");
  return v;
}

// theta or dz series from CSV (time,value; or one column of values) or HDF5.
an::Series load_series(const Common& a, const char* log, bool* from_hdf5, int* used_point) {
  if (is_hdf5(a.file)) {
    *from_hdf5 = true;
    H5File f(a.file);
    int p = 0;
    if (a.point) {
      p = *a.point;
    } else {
      const auto idx = point_indices(f);
      if (idx.empty()) throw InputError(a.file + ": no points under /entry/points");
      if (idx.size() > 1) throw InputError(a.file + " holds " + std::to_string(idx.size()) + " points: choose one with --point N");
      p = idx.front();
    }
    *used_point = p;
    const std::string g = point_group(p);
    if (!f.exists(g)) throw InputError(a.file + ": no point " + std::to_string(p) + " (" + g + ")");
    return read_log(f, g + "/" + log);
  }
  *from_hdf5 = false;
  if (a.point) throw std::invalid_argument("--point applies to HDF5 run files only");
  const Table t = read_csv(a.file);
  an::Series s;
  if (t.size() == 1) {
    s.v = t[0];
  } else {
    s.t = t[0];
    s.v = t[1];
  }
  return s;
}

const std::vector<std::string> omega_header = {"omega_rad_s", "stderr_rad_s", "naive_stderr_rad_s", "samples", "block_size",
                                                "stderr_converged", "stalled", "ok", "t_span_s"};

std::vector<nlohmann::json> omega_cells(const an::OmegaEstimate& e) {
  return {cell(e.omega_rad_s), cell(e.stderr_rad_s), cell(e.naive_stderr_rad_s), e.samples_used, e.block_size,
          e.stderr_converged ? 1 : 0, e.stalled ? 1 : 0, e.ok ? 1 : 0, cell(e.t_span_s)};
}

// theta(t) fit to a slope, refused when the input cannot give an honest one.
an::OmegaEstimate checked_omega(const an::Series& s, const an::OmegaOptions& o, const std::string& where) {
  require_increasing_times(s, where);
  require_squarable(s, where, "theta must be in rad (an angle this large is not one)");
  if (finite_count(s) < 3) {
    throw InputError(where + ": omega needs at least 3 valid samples over a time span; it has " + std::to_string(finite_count(s)));
  }
  const an::OmegaEstimate e = an::estimate_omega(s, o);
  if (!e.ok || !std::isfinite(e.omega_rad_s) || !std::isfinite(e.stderr_rad_s)) {
    throw InputError(where + ": no finite omega from these samples (fewer than 3 valid ones, or no time span)");
  }
  return e;
}

int run_omega(const OmegaArgs& a, std::ostream& out, std::ostream&) {
  an::OmegaOptions o;
  o.wrap_period_rad = parse_wrap(a.wrap);
  o.stall_threshold_rad_s = a.stall;
  o.min_blocks = a.min_blocks;
  // A run file without --point: one row per point.
  if (is_hdf5(a.file) && !a.point && !a.instantaneous_s) {
    H5File f(a.file);
    const auto idx = point_indices(f);
    if (idx.empty()) throw InputError(a.file + ": no points under /entry/points");
    Rows rows;
    rows.header = {"point", "frequency_hz"};
    rows.header.insert(rows.header.end(), omega_header.begin(), omega_header.end());
    for (int p : idx) {
      const std::string g = point_group(p);
      const an::Series s = read_log(f, g + "/theta");
      std::vector<nlohmann::json> row = {p, cell(f.attr_double(g, "frequency_hz"))};
      const auto cells = omega_cells(an::estimate_omega(s, o));  // a failed point stays a row with ok = 0
      row.insert(row.end(), cells.begin(), cells.end());
      rows.add(std::move(row));
    }
    rows.print(out, a.as_json());
    return 0;
  }
  bool h5 = false;
  int point = -1;
  const an::Series s = load_series(a, "theta", &h5, &point);
  if (s.t.empty()) throw InputError(a.file + ": omega needs two columns, time (s) and theta (rad)");
  if (a.instantaneous_s) {
    require_increasing_times(s, a.file);
    require_squarable(s, a.file, "theta must be in rad (an angle this large is not one)");
    const an::Series w = an::instantaneous_omega(s, *a.instantaneous_s, o);
    Rows rows;
    rows.header = {"time_s", "omega_rad_s"};
    for (std::size_t i = 0; i < w.size(); ++i)
      if (w.valid[i]) rows.add({cell(w.t[i]), cell(w.v[i])});
    rows.print(out, a.as_json());
    return 0;
  }
  Rows rows;
  rows.header = omega_header;
  rows.add(omega_cells(checked_omega(s, o, a.file)));
  rows.print(out, a.as_json());
  return 0;
}

// The sampling frequency from the time column's median step (with a warning when it varies).
double sampling_frequency(const an::Series& s, const std::string& file, std::ostream& err) {
  if (s.t.size() < 2) throw std::invalid_argument("--fs is required when the file has no time column");
  require_increasing_times(s, file);
  std::vector<double> dt;
  for (std::size_t i = 1; i < s.t.size(); ++i) dt.push_back(s.t[i] - s.t[i - 1]);
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  const double med = dt[dt.size() / 2];
  double worst = 0.0;
  for (std::size_t i = 1; i < s.t.size(); ++i) worst = std::max(worst, std::fabs((s.t[i] - s.t[i - 1]) / med - 1.0));
  if (worst > 0.01)
    err << "rheovane analyze psd: time steps vary by up to " << worst * 100
        << "% of the median; samples are taken as uniform at fs = " << num(1.0 / med) << " Hz\n";
  return 1.0 / med;
}

// What the PSD column holds, by scaling and by what the values were in.
std::string psd_column(const an::WelchOptions& o, bool run_file_mm) {
  const std::string unit = run_file_mm ? "mm" : "units";
  return o.scaling == an::Scaling::density ? "psd_" + unit + "2_per_hz" : "power_" + unit + "2";
}

int run_psd(const PsdArgs& a, std::ostream& out, std::ostream& err) {
  bool h5 = false;
  int point = -1;
  an::Series s = load_series(a, "dz", &h5, &point);
  an::WelchOptions o;
  o.nperseg = a.nperseg;
  o.noverlap = a.noverlap;
  o.window = an::parse_window(a.window);
  o.detrend = an::parse_detrend(a.detrend);
  o.scaling = an::parse_scaling(a.scaling);
  constexpr std::size_t min_samples = 8;
  if (finite_count(s) < min_samples) {
    throw InputError(a.file + ": a spectrum needs at least " + std::to_string(min_samples) + " valid samples; it has " +
                     std::to_string(finite_count(s)));
  }
  o.fs = a.fs ? *a.fs : sampling_frequency(s, a.file, err);
  if (a.fs && !s.t.empty()) require_increasing_times(s, a.file);
  // Run files store dz in m; the PSD is reported in mm^2/Hz unless --scale says otherwise.
  const double scale = a.scale ? *a.scale : (h5 ? 1e3 : 1.0);
  if (scale != 1.0)
    for (auto& v : s.v) v *= scale;
  require_squarable(s, a.file, "rescale them first (--scale)");
  const an::Spectrum sp = an::welch(s, o);
  if (sp.segments == 0 && !sp.power.empty())
    err << "rheovane analyze psd: every segment holds a flagged or missing sample; no spectrum\n";
  Rows rows;
  if (a.peaks_hz) {
    const auto r = an::find_drive_peaks(sp, *a.peaks_hz, a.harmonics);
    const std::string power = psd_column(o, h5 && !a.scale);
    rows.header = {"kind", "multiple", "frequency_hz", power, "noise_floor", "significance"};
    for (std::size_t k = 0; k < r.harmonics.size(); ++k) {
      const auto& p = r.harmonics[k];
      rows.add({"harmonic", k + 1, cell(p.frequency_hz), cell(p.power), cell(p.noise_floor), cell(p.significance)});
    }
    for (std::size_t k = 0; k < r.subharmonics.size(); ++k) {
      const auto& p = r.subharmonics[k];
      rows.add({"subharmonic", static_cast<double>(k) + 0.5, cell(p.frequency_hz), cell(p.power), cell(p.noise_floor),
                cell(p.significance)});
    }
    rows.add({"period_doubling_index", nullptr, nullptr, nullptr, nullptr, cell(r.period_doubling_index)});
    rows.print(out, a.as_json());
    return 0;
  }
  rows.header = {"frequency_hz", psd_column(o, h5 && !a.scale)};
  for (std::size_t k = 0; k < sp.power.size(); ++k) rows.add({cell(sp.frequency_hz[k]), cell(sp.power[k])});
  rows.print(out, a.as_json());
  return 0;
}

// omega(f) points of a run file (NXdata signal with its errors) or a CSV; the amplitude a run file records.
std::vector<an::SweepPoint> load_sweep(const TransitionArgs& a, std::optional<double>& amplitude_m) {
  std::vector<an::SweepPoint> pts;
  if (is_hdf5(a.file)) {
    H5File f(a.file);
    const auto fr = f.read<double>("/entry/data/frequency", H5T_NATIVE_DOUBLE);
    const auto w = f.read<double>("/entry/data/omega", H5T_NATIVE_DOUBLE);
    std::vector<double> e(fr.size(), 0.0);
    // NeXus names the uncertainty of a signal "<signal>_errors"; accept the singular too.
    for (const char* name : {"/entry/data/omega_errors", "/entry/data/omega_error"}) {
      if (f.exists(name)) {
        e = f.read<double>(name, H5T_NATIVE_DOUBLE);
        break;
      }
    }
    if (!amplitude_m) {
      if (const auto mm = f.attr_double("/entry", "amplitude_mm"); mm && *mm > 0.0) amplitude_m = *mm * 1e-3;
    }
    if (w.size() != fr.size() || e.size() != fr.size()) throw InputError(a.file + ": /entry/data arrays differ in length");
    for (std::size_t i = 0; i < fr.size(); ++i) pts.push_back({fr[i], w[i], e[i]});
    return pts;
  }
  if (a.point) throw std::invalid_argument("--point applies to HDF5 run files only");
  const Table t = read_csv(a.file);
  if (t.size() < 2) throw InputError(a.file + ": transitions need columns frequency (Hz), omega[, error]");
  for (std::size_t i = 0; i < t[0].size(); ++i) pts.push_back({t[0][i], t[1][i], t.size() > 2 ? t[2][i] : 0.0});
  return pts;
}

int run_transitions(const TransitionArgs& a, std::ostream& out, std::ostream&) {
  std::optional<double> amplitude;  // --amplitude-mm, or a run file's /entry@amplitude_mm
  if (a.amplitude_mm) amplitude = *a.amplitude_mm * 1e-3;
  const std::vector<an::SweepPoint> pts = load_sweep(a, amplitude);
  an::TransitionOptions o;
  o.onset_fraction = a.onset;
  o.recovery_fraction = a.recovery;
  o.min_significance = a.significance;
  const auto tr = an::detect_transitions(pts, o);
  Rows rows;
  rows.header = {"quantity", "value", "error"};
  rows.add({"moving", tr.moving ? 1 : 0, nullptr});
  rows.add({"omega_max_rad_s", cell(tr.omega_max), cell(tr.omega_max_err)});
  rows.add({"f1_hz", cell(tr.f1_hz), cell(tr.f1_err_hz)});
  rows.add({"f_max_hz", cell(tr.f_max_hz), cell(tr.f_max_err_hz)});
  rows.add({"f2_hz", cell(tr.f2_hz), cell(tr.f2_err_hz)});
  if (tr.f1_hz && tr.f2_hz) {
    double rel = 0.0;
    if (tr.f1_err_hz && tr.f2_err_hz) rel = std::hypot(*tr.f1_err_hz / *tr.f1_hz, *tr.f2_err_hz / *tr.f2_hz);
    const double ratio = *tr.f2_hz / *tr.f1_hz;
    rows.add({"f2_over_f1", cell(ratio), cell(ratio * rel)});
  }
  if (amplitude) {
    rows.add({"amplitude_mm", cell(*amplitude * 1e3), nullptr});
    rows.add({"theory_f1_hz", cell(an::theory_f1_hz(*amplitude, a.g)), nullptr});
    rows.add({"capozza_f2_hz", cell(an::capozza_f2_hz(*amplitude, a.g)), nullptr});
  }
  rows.add({"frequencies", tr.frequencies, nullptr});
  rows.add({"bootstrap_resamples", tr.bootstrap_resamples, nullptr});
  rows.add({"note", tr.note, nullptr});
  if (!a.classify) {
    rows.print(out, a.as_json());
    return 0;
  }
  Rows points;
  points.header = {"frequency_hz", "omega_rad_s", "omega_err_rad_s", "regime"};
  std::vector<an::SweepPoint> sorted = pts;
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const an::SweepPoint& x, const an::SweepPoint& y) { return x.frequency_hz < y.frequency_hz; });
  for (const auto& p : sorted)
    points.add({cell(p.frequency_hz), cell(p.omega), cell(p.omega_err),
                std::string(an::to_string(an::classify_point(p.frequency_hz, p.omega, tr)))});
  if (a.as_json()) {
    std::ostringstream t, q;
    rows.print(t, true);
    points.print(q, true);
    out << nlohmann::json{{"transitions", nlohmann::json::parse(t.str())}, {"points", nlohmann::json::parse(q.str())}}.dump(2)
        << '\n';
    return 0;
  }
  rows.print(out, false);
  out << '\n';
  points.print(out, false);
  return 0;
}

template <class F>
int guarded(std::ostream& out, std::ostream& err, bool as_json, F&& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    return report_failure(out, err, as_json, "rheovane analyze", e.what(), exit_code::usage);  // bad input or options
  }
}

void add_common(CLI::App* sub, Common& c, const bool* json_own, const bool* json_global) {
  c.json_own = json_own;
  c.json_global = json_global;
  sub->add_option("FILE", c.file, "CSV file or a run's HDF5 file")->required()->check(CLI::ExistingFile);
  sub->add_option("--point", c.point, "HDF5 run files: the point to analyse (point_NNN)")->check(CLI::NonNegativeNumber);
}

// Builds the analyze subcommand; results go to out/err, the exit code to exit_code.
CLI::App* build(CLI::App& app, int& exit_code, std::ostream& out, std::ostream& err, const bool* json_global) {
  auto* an_cmd = app.add_subcommand("analyze", "analyse data locally: omega, PSD or transitions from a CSV or run file");
  an_cmd->require_subcommand(1);
  auto json_own = std::make_shared<bool>(false);
  an_cmd->add_flag("--json", *json_own, "print the result (and errors) as JSON: an array of objects keyed by the CSV header");

  auto om = std::make_shared<OmegaArgs>();
  auto* o = an_cmd->add_subcommand("omega", "omega +- its standard error from theta(t) (CSV: time_s,theta_rad)");
  add_common(o, *om, json_own.get(), json_global);
  o->add_option("--wrap", om->wrap, "theta is wrapped modulo this period, rad (e.g. 2pi); 0: not wrapped")
      ->capture_default_str();
  o->add_option("--stall-threshold", om->stall, "rad/s: |omega| below max(this, 2 stderr) is stalled")->capture_default_str();
  o->add_option("--instantaneous", om->instantaneous_s, "print omega(t) from a sliding fit over this many seconds");
  o->add_option("--min-blocks", om->min_blocks, "blocking: fewest blocks a level may have")->capture_default_str();
  o->callback([om, json_own, &exit_code, &out, &err] {
    exit_code = guarded(out, err, om->as_json(), [&] { return run_omega(*om, out, err); });
  });

  auto ps = std::make_shared<PsdArgs>();
  auto* p = an_cmd->add_subcommand("psd", "Welch power spectral density, as scipy.signal.welch (CSV: time_s,value or value)");
  add_common(p, *ps, json_own.get(), json_global);
  p->add_option("--fs", ps->fs, "sampling frequency, Hz (default: from the time column)");
  p->add_option("--nperseg", ps->nperseg, "segment length")->capture_default_str()->check(CLI::PositiveNumber);
  p->add_option("--noverlap", ps->noverlap, "overlap between segments (default nperseg // 2)");
  p->add_option("--window", ps->window, "hann, hamming, blackman, boxcar")->capture_default_str();
  p->add_option("--detrend", ps->detrend, "none (or false), constant, linear")->capture_default_str();
  p->add_option("--scaling", ps->scaling, "density (units^2/Hz) or spectrum (units^2)")->capture_default_str();
  p->add_option("--scale", ps->scale, "multiply values by this first (default: 1e3 for a run file's dz in m, giving mm^2/Hz; 1 for CSV)");
  p->add_option("--peaks", ps->peaks_hz, "print the drive's lines at k f and (k+1/2) f for this f, Hz, instead");
  p->add_option("--harmonics", ps->harmonics, "how many k f lines with --peaks")->capture_default_str();
  p->callback([ps, json_own, &exit_code, &out, &err] {
    exit_code = guarded(out, err, ps->as_json(), [&] { return run_psd(*ps, out, err); });
  });

  auto tr = std::make_shared<TransitionArgs>();
  auto* t = an_cmd->add_subcommand("transitions", "omega_max, f1, f_max, f2 from omega(f) (CSV: frequency_hz,omega[,error])");
  add_common(t, *tr, json_own.get(), json_global);
  t->add_option("--onset-fraction", tr->onset, "f1: first upward crossing of this fraction of omega_max")->capture_default_str();
  t->add_option("--recovery-fraction", tr->recovery, "f2: downward crossing of this fraction (0.25 for the seed's simulations)")
      ->capture_default_str();
  t->add_option("--min-significance", tr->significance, "omega_max must exceed this many errors")->capture_default_str();
  t->add_option("--amplitude-mm", tr->amplitude_mm,
                 "drive amplitude A, mm (as for sweep): also print the theory lines f1 and Capozza's f2 (run files: their own)")
      ->check(CLI::PositiveNumber);
  t->add_option("--g", tr->g, "gravity, m/s^2")->capture_default_str();
  t->add_flag("--classify", tr->classify, "also print each point's regime (frictional, fluidized, recovered)");
  t->callback([tr, json_own, &exit_code, &out, &err] {
    exit_code = guarded(out, err, tr->as_json(), [&] { return run_transitions(*tr, out, err); });
  });
  return an_cmd;
}

}  // namespace

void add_analyze_command(CLI::App& app, int& exit_code, const bool& json_output) {
  build(app, exit_code, std::cout, std::cerr, &json_output);
}

int run_analyze(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CLI::App app{"rheovane"};
  int exit_code = 0;
  build(app, exit_code, out, err, nullptr);
  std::vector<std::string> argv = {"analyze"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::reverse(argv.begin(), argv.end());  // CLI11 takes a reversed vector
  try {
    app.parse(argv);
  } catch (const CLI::ParseError& e) {
    std::ostringstream o, eo;
    const int rc = app.exit(e, o, eo);
    out << o.str();
    err << eo.str();
    return rc == 0 ? 0 : 2;
  }
  return exit_code;
}

}  // namespace rheovane::cli
