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
#include <stdexcept>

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

bool is_hdf5(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  return in.gcount() == 8 && std::string(sig, 8) == std::string("\x89HDF\r\n\x1a\n", 8);
}

class H5File {
 public:
  explicit H5File(const std::string& path) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by us, not printed by HDF5
    id_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (id_ < 0) throw InputError("cannot open HDF5 file " + path);
  }
  ~H5File() {
    if (id_ >= 0) H5Fclose(id_);
  }
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;

  [[nodiscard]] bool exists(const std::string& p) const {
    // Check each level, as H5Lexists requires the parents to exist.
    std::size_t pos = 0;
    while ((pos = p.find('/', pos + 1)) != std::string::npos)
      if (H5Lexists(id_, p.substr(0, pos).c_str(), H5P_DEFAULT) <= 0) return false;
    return H5Lexists(id_, p.c_str(), H5P_DEFAULT) > 0;
  }

  template <class T>
  std::vector<T> read(const std::string& p, hid_t type) const {
    if (!exists(p)) throw InputError("no dataset " + p + " in the file");
    const hid_t ds = H5Dopen2(id_, p.c_str(), H5P_DEFAULT);
    if (ds < 0) throw InputError("cannot open dataset " + p);
    const hid_t space = H5Dget_space(ds);
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    std::vector<T> v(n > 0 ? static_cast<std::size_t>(n) : 0);
    herr_t rc = 0;
    if (!v.empty()) rc = H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(space);
    H5Dclose(ds);
    if (rc < 0) throw InputError("cannot read dataset " + p);
    return v;
  }

  [[nodiscard]] std::vector<std::string> children(const std::string& group) const {
    std::vector<std::string> names;
    if (!exists(group)) return names;
    const hid_t g = H5Gopen2(id_, group.c_str(), H5P_DEFAULT);
    if (g < 0) return names;
    H5G_info_t info;
    if (H5Gget_info(g, &info) >= 0) {
      for (hsize_t i = 0; i < info.nlinks; ++i) {
        char buf[256];
        const ssize_t len = H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, buf, sizeof buf, H5P_DEFAULT);
        if (len > 0) names.emplace_back(buf, static_cast<std::size_t>(std::min<ssize_t>(len, 255)));
      }
    }
    H5Gclose(g);
    return names;
  }

  [[nodiscard]] std::optional<double> attr_double(const std::string& obj, const std::string& name) const {
    if (!exists(obj) || H5Aexists_by_name(id_, obj.c_str(), name.c_str(), H5P_DEFAULT) <= 0) return std::nullopt;
    const hid_t a = H5Aopen_by_name(id_, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    double v = 0;
    const herr_t rc = H5Aread(a, H5T_NATIVE_DOUBLE, &v);
    H5Aclose(a);
    if (rc < 0) return std::nullopt;
    return v;
  }

 private:
  hid_t id_ = -1;
};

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

struct Csv {
  std::ostream& out;
  explicit Csv(std::ostream& o) : out(o) { out << std::setprecision(17); }
};

std::string num(double v) {
  if (std::isnan(v)) return "nan";
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}
std::string opt(const std::optional<double>& v) { return v ? num(*v) : ""; }
std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// -------------------------------------------------------------------------------- commands

struct Common {
  std::string file;
  std::optional<int> point;
};

struct OmegaArgs : Common {
  std::string wrap = "0";
  double stall = 0.0;
  std::optional<double> instantaneous_s;
  std::size_t min_blocks = 8;
};

struct PsdArgs : Common {
  std::optional<double> fs;
  std::size_t nperseg = 256;
  std::optional<std::size_t> noverlap;
  std::string window = "hann", detrend = "constant", scaling = "density";
  std::optional<double> scale;
  std::optional<double> peaks_hz;
  int harmonics = 4;
};

struct TransitionArgs : Common {
  double onset = 0.1, recovery = 0.5, significance = 3.0;
  std::optional<double> amplitude_m;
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

int run_omega(const OmegaArgs& a, std::ostream& out, std::ostream& err) {
  an::OmegaOptions o;
  o.wrap_period_rad = parse_wrap(a.wrap);
  o.stall_threshold_rad_s = a.stall;
  o.min_blocks = a.min_blocks;
  Csv csv(out);
  auto print_estimate_header = [&](bool with_point) {
    if (with_point) out << "point,frequency_hz,";
    out << "omega_rad_s,stderr_rad_s,naive_stderr_rad_s,samples,block_size,stderr_converged,stalled,ok,t_span_s\n";
  };
  auto print_estimate = [&](const an::OmegaEstimate& e) {
    out << num(e.omega_rad_s) << ',' << num(e.stderr_rad_s) << ',' << num(e.naive_stderr_rad_s) << ','
        << e.samples_used << ',' << e.block_size << ',' << (e.stderr_converged ? 1 : 0) << ','
        << (e.stalled ? 1 : 0) << ',' << (e.ok ? 1 : 0) << ',' << num(e.t_span_s) << '\n';
  };
  // A run file without --point: one row per point.
  if (is_hdf5(a.file) && !a.point && !a.instantaneous_s) {
    H5File f(a.file);
    const auto idx = point_indices(f);
    if (idx.empty()) throw InputError(a.file + ": no points under /entry/points");
    print_estimate_header(true);
    for (int p : idx) {
      const std::string g = point_group(p);
      const an::Series s = read_log(f, g + "/theta");
      const auto e = an::estimate_omega(s, o);
      out << p << ',' << num(f.attr_double(g, "frequency_hz").value_or(std::nan(""))) << ',';
      print_estimate(e);
    }
    return 0;
  }
  bool h5 = false;
  int point = -1;
  const an::Series s = load_series(a, "theta", &h5, &point);
  if (s.t.empty()) throw InputError(a.file + ": omega needs two columns, time (s) and theta (rad)");
  if (a.instantaneous_s) {
    const an::Series w = an::instantaneous_omega(s, *a.instantaneous_s, o);
    out << "time_s,omega_rad_s\n";
    for (std::size_t i = 0; i < w.size(); ++i)
      if (w.valid[i]) out << num(w.t[i]) << ',' << num(w.v[i]) << '\n';
    return 0;
  }
  const auto e = an::estimate_omega(s, o);
  print_estimate_header(false);
  print_estimate(e);
  if (!e.ok) err << "rheovane analyze omega: fewer than 3 valid samples or no time span\n";
  (void)csv;
  return 0;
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
  if (a.fs) {
    o.fs = *a.fs;
  } else {
    if (s.t.size() < 2) throw std::invalid_argument("--fs is required when the file has no time column");
    std::vector<double> dt;
    for (std::size_t i = 1; i < s.t.size(); ++i)
      if (std::isfinite(s.t[i]) && std::isfinite(s.t[i - 1])) dt.push_back(s.t[i] - s.t[i - 1]);
    if (dt.empty()) throw InputError(a.file + ": no usable time stamps; give --fs");
    std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
    const double med = dt[dt.size() / 2];
    if (!(med > 0.0)) throw InputError(a.file + ": time stamps do not increase; give --fs");
    o.fs = 1.0 / med;
    double worst = 0.0;
    for (std::size_t i = 1; i < s.t.size(); ++i) worst = std::max(worst, std::fabs((s.t[i] - s.t[i - 1]) / med - 1.0));
    if (worst > 0.01)
      err << "rheovane analyze psd: time steps vary by up to " << worst * 100
          << "% of the median; samples are taken as uniform at fs = " << num(o.fs) << " Hz\n";
  }
  // Run files store dz in m; the PSD is reported in mm^2/Hz unless --scale says otherwise.
  const double scale = a.scale ? *a.scale : (h5 ? 1e3 : 1.0);
  if (scale != 1.0)
    for (auto& v : s.v) v *= scale;
  const an::Spectrum sp = an::welch(s, o);
  if (sp.segments == 0 && !sp.power.empty())
    err << "rheovane analyze psd: every segment holds a flagged or missing sample; no spectrum\n";
  if (a.peaks_hz) {
    const auto r = an::find_drive_peaks(sp, *a.peaks_hz, a.harmonics);
    out << "kind,multiple,frequency_hz,power,noise_floor,significance\n";
    for (std::size_t k = 0; k < r.harmonics.size(); ++k) {
      const auto& p = r.harmonics[k];
      out << "harmonic," << k + 1 << ',' << num(p.frequency_hz) << ',' << num(p.power) << ','
          << num(p.noise_floor) << ',' << num(p.significance) << '\n';
    }
    for (std::size_t k = 0; k < r.subharmonics.size(); ++k) {
      const auto& p = r.subharmonics[k];
      out << "subharmonic," << num(static_cast<double>(k) + 0.5) << ',' << num(p.frequency_hz) << ',' << num(p.power)
          << ',' << num(p.noise_floor) << ',' << num(p.significance) << '\n';
    }
    out << "period_doubling_index,," << ",," << num(r.period_doubling_index) << ",\n";
    return 0;
  }
  out << "frequency_hz,power\n";
  for (std::size_t k = 0; k < sp.power.size(); ++k) out << num(sp.frequency_hz[k]) << ',' << num(sp.power[k]) << '\n';
  return 0;
}

int run_transitions(const TransitionArgs& a, std::ostream& out, std::ostream&) {
  std::vector<an::SweepPoint> pts;
  std::optional<double> amplitude = a.amplitude_m;  // a run file's /entry@amplitude_mm otherwise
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
    if (!amplitude) {
      if (const auto mm = f.attr_double("/entry", "amplitude_mm"); mm && *mm > 0.0) amplitude = *mm * 1e-3;
    }
    if (w.size() != fr.size() || e.size() != fr.size()) throw InputError(a.file + ": /entry/data arrays differ in length");
    for (std::size_t i = 0; i < fr.size(); ++i) pts.push_back({fr[i], w[i], e[i]});
  } else {
    if (a.point) throw std::invalid_argument("--point applies to HDF5 run files only");
    const Table t = read_csv(a.file);
    if (t.size() < 2) throw InputError(a.file + ": transitions need columns frequency (Hz), omega[, error]");
    for (std::size_t i = 0; i < t[0].size(); ++i) pts.push_back({t[0][i], t[1][i], t.size() > 2 ? t[2][i] : 0.0});
  }
  an::TransitionOptions o;
  o.onset_fraction = a.onset;
  o.recovery_fraction = a.recovery;
  o.min_significance = a.significance;
  const auto tr = an::detect_transitions(pts, o);
  out << "quantity,value,error\n";
  out << "moving," << (tr.moving ? 1 : 0) << ",\n";
  out << "omega_max_rad_s," << num(tr.omega_max) << ',' << num(tr.omega_max_err) << '\n';
  out << "f1_hz," << opt(tr.f1_hz) << ',' << opt(tr.f1_err_hz) << '\n';
  out << "f_max_hz," << opt(tr.f_max_hz) << ',' << opt(tr.f_max_err_hz) << '\n';
  out << "f2_hz," << opt(tr.f2_hz) << ',' << opt(tr.f2_err_hz) << '\n';
  if (tr.f1_hz && tr.f2_hz) {
    double rel = 0.0;
    if (tr.f1_err_hz && tr.f2_err_hz)
      rel = std::hypot(*tr.f1_err_hz / *tr.f1_hz, *tr.f2_err_hz / *tr.f2_hz);
    const double ratio = *tr.f2_hz / *tr.f1_hz;
    out << "f2_over_f1," << num(ratio) << ',' << num(ratio * rel) << '\n';
  }
  if (amplitude) {
    out << "amplitude_m," << num(*amplitude) << ",\n";
    out << "theory_f1_hz," << num(an::theory_f1_hz(*amplitude, a.g)) << ",\n";
    out << "capozza_f2_hz," << num(an::capozza_f2_hz(*amplitude, a.g)) << ",\n";
  }
  out << "frequencies," << tr.frequencies << ",\n";
  out << "bootstrap_resamples," << tr.bootstrap_resamples << ",\n";
  out << "note," << quoted(tr.note) << ",\n";
  if (a.classify) {
    out << "\nfrequency_hz,omega_rad_s,omega_err_rad_s,regime\n";
    std::vector<an::SweepPoint> sorted = pts;
    std::stable_sort(sorted.begin(), sorted.end(),
                     [](const an::SweepPoint& x, const an::SweepPoint& y) { return x.frequency_hz < y.frequency_hz; });
    for (const auto& p : sorted)
      out << num(p.frequency_hz) << ',' << num(p.omega) << ',' << num(p.omega_err) << ','
          << an::to_string(an::classify_point(p.frequency_hz, p.omega, tr)) << '\n';
  }
  return 0;
}

template <class F>
int guarded(std::ostream& err, F&& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    err << "rheovane analyze: " << e.what() << "\n";
    return 2;  // exit_code::usage: bad input file or options
  }
}

void add_common(CLI::App* sub, Common& c) {
  sub->add_option("FILE", c.file, "CSV file or a run's HDF5 file")->required()->check(CLI::ExistingFile);
  sub->add_option("--point", c.point, "HDF5 run files: the point to analyse (point_NNN)")->check(CLI::NonNegativeNumber);
}

// Builds the analyze subcommand; results go to out/err, the exit code to exit_code.
CLI::App* build(CLI::App& app, int& exit_code, std::ostream& out, std::ostream& err) {
  auto* an_cmd = app.add_subcommand("analyze", "analyse data locally: omega, PSD or transitions from a CSV or run file");
  an_cmd->require_subcommand(1);

  auto om = std::make_shared<OmegaArgs>();
  auto* o = an_cmd->add_subcommand("omega", "omega +- its standard error from theta(t) (CSV: time_s,theta_rad)");
  add_common(o, *om);
  o->add_option("--wrap", om->wrap, "theta is wrapped modulo this period, rad (e.g. 2pi); 0: not wrapped")
      ->capture_default_str();
  o->add_option("--stall-threshold", om->stall, "rad/s: |omega| below max(this, 2 stderr) is stalled")->capture_default_str();
  o->add_option("--instantaneous", om->instantaneous_s, "print omega(t) from a sliding fit over this many seconds");
  o->add_option("--min-blocks", om->min_blocks, "blocking: fewest blocks a level may have")->capture_default_str();
  o->callback([om, &exit_code, &out, &err] { exit_code = guarded(err, [&] { return run_omega(*om, out, err); }); });

  auto ps = std::make_shared<PsdArgs>();
  auto* p = an_cmd->add_subcommand("psd", "Welch power spectral density, as scipy.signal.welch (CSV: time_s,value or value)");
  add_common(p, *ps);
  p->add_option("--fs", ps->fs, "sampling frequency, Hz (default: from the time column)");
  p->add_option("--nperseg", ps->nperseg, "segment length")->capture_default_str()->check(CLI::PositiveNumber);
  p->add_option("--noverlap", ps->noverlap, "overlap between segments (default nperseg // 2)");
  p->add_option("--window", ps->window, "hann, hamming, blackman, boxcar")->capture_default_str();
  p->add_option("--detrend", ps->detrend, "none (or false), constant, linear")->capture_default_str();
  p->add_option("--scaling", ps->scaling, "density (units^2/Hz) or spectrum (units^2)")->capture_default_str();
  p->add_option("--scale", ps->scale, "multiply values by this first (default: 1e3 for a run file's dz in m, giving mm^2/Hz; 1 for CSV)");
  p->add_option("--peaks", ps->peaks_hz, "print the drive's lines at k f and (k+1/2) f for this f, Hz, instead");
  p->add_option("--harmonics", ps->harmonics, "how many k f lines with --peaks")->capture_default_str();
  p->callback([ps, &exit_code, &out, &err] { exit_code = guarded(err, [&] { return run_psd(*ps, out, err); }); });

  auto tr = std::make_shared<TransitionArgs>();
  auto* t = an_cmd->add_subcommand("transitions", "omega_max, f1, f_max, f2 from omega(f) (CSV: frequency_hz,omega[,error])");
  add_common(t, *tr);
  t->add_option("--onset-fraction", tr->onset, "f1: first upward crossing of this fraction of omega_max")->capture_default_str();
  t->add_option("--recovery-fraction", tr->recovery, "f2: downward crossing of this fraction (0.25 for the seed's simulations)")
      ->capture_default_str();
  t->add_option("--min-significance", tr->significance, "omega_max must exceed this many errors")->capture_default_str();
  t->add_option("--amplitude", tr->amplitude_m, "drive amplitude, m: also print the theory lines f1 and Capozza's f2 (run files: from /entry@amplitude_mm)");
  t->add_option("--g", tr->g, "gravity, m/s^2")->capture_default_str();
  t->add_flag("--classify", tr->classify, "also print each point's regime (frictional, fluidized, recovered)");
  t->callback([tr, &exit_code, &out, &err] { exit_code = guarded(err, [&] { return run_transitions(*tr, out, err); }); });
  return an_cmd;
}

}  // namespace

void add_analyze_command(CLI::App& app, int& exit_code) { build(app, exit_code, std::cout, std::cerr); }

int run_analyze(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CLI::App app{"rheovane"};
  int exit_code = 0;
  build(app, exit_code, out, err);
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
