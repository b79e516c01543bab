#include "plot_command.hpp"

#include <plplot.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <stdexcept>

#include "exit_codes.hpp"
#include "guarded.hpp"
#include "h5_file.hpp"
#include "plot_data.hpp"
#include "rheovane/analysis/omega.hpp"
#include "rpc_client.hpp"

namespace rheovane::cli {
namespace {

using plot::Series;
using plot::SweepCurve;

// cmap0 slots: a white page, black axes, then the curves' colours (colour-blind safe order).
enum Colour : PLINT { page = 0, ink = 1, blue = 2, red = 3, green = 4, orange = 5, grey = 6, purple = 7, cyan = 8 };
constexpr PLINT curve_colours[] = {blue, red, green, orange, purple, cyan};

PLINT regime_colour(const std::string& regime) {
  if (regime == "fluidized") return red;
  if (regime == "recovered") return green;
  return blue;  // frictional (the vane does not turn)
}

// One output file: the device from its extension, a journal-column page, closed on scope exit.
class Figure {
 public:
  Figure(const std::string& path, int subpages) {
    const std::string ext = std::filesystem::path(path).extension().string();
    const char* device = ext == ".png" ? "pngcairo" : ext == ".svg" ? "svgcairo" : ext == ".pdf" ? "pdfcairo" : nullptr;
    if (!device) throw std::invalid_argument("-o " + path + ": the file must end in .png, .svg or .pdf");
    plsdev(device);
    plsfnam(path.c_str());
    // 3.4 in wide (a journal column); PNG at 300 dpi, vector formats in points.
    if (ext == ".png") {
      plspage(0, 0, 1020, 780 * subpages, 0, 0);
    } else {
      plspage(0, 0, 245, 190 * subpages, 0, 0);
    }
    plscmap0n(16);
    plscol0(page, 255, 255, 255);
    plscol0(ink, 0, 0, 0);
    plscol0(blue, 0, 114, 178);
    plscol0(red, 213, 94, 0);
    plscol0(green, 0, 158, 115);
    plscol0(orange, 230, 159, 0);
    plscol0(grey, 120, 120, 120);
    plscol0(purple, 204, 121, 167);
    plscol0(cyan, 86, 180, 233);
    plstar(1, subpages);
    plfontld(1);
    plschr(0.0, 0.9);
  }
  ~Figure() { plend(); }
  Figure(const Figure&) = delete;
  Figure& operator=(const Figure&) = delete;
};

struct Range {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  // Widened by a margin so points do not sit on the frame; a flat range gets a unit width.
  [[nodiscard]] Range padded(double fraction = 0.05) const {
    if (!(hi >= lo)) return {0.0, 1.0};
    const double w = hi > lo ? hi - lo : std::max(1.0, std::fabs(hi));
    return {lo - fraction * w, hi + fraction * w};
  }
};

void frame(Range x, Range y, const char* xlabel, const char* ylabel, const std::string& title, PLINT axis = 0) {
  plcol0(ink);
  plenv(x.lo, x.hi, y.lo, y.hi, 0, axis);
  pllab(xlabel, ylabel, title.c_str());
}

void vertical_line(double x, Range y, PLINT colour, PLINT style) {
  const PLFLT xs[2] = {x, x}, ys[2] = {y.lo, y.hi};
  plcol0(colour);
  pllsty(style);
  plline(2, xs, ys);
  pllsty(1);
}

// A translucent band in `colour` (its own RGB, a quarter opaque) across the frame's height.
void band(double x0, double x1, Range y, PLINT colour) {
  const PLFLT xs[4] = {x0, x1, x1, x0}, ys[4] = {y.lo, y.lo, y.hi, y.hi};
  PLINT r = 0, g = 0, b = 0;
  PLFLT alpha = 1.0;
  plgcol0a(colour, &r, &g, &b, &alpha);
  plscol0a(colour, r, g, b, 0.25);
  plcol0(colour);
  plfill(4, xs, ys);
  plscol0a(colour, r, g, b, alpha);
}

struct LegendEntry {
  std::string text;
  PLINT colour;
  bool line;  // a line (theory, transition) or a symbol (data)
  PLINT style = 1;
};

void legend(const std::vector<LegendEntry>& entries) {
  const auto n = static_cast<PLINT>(entries.size());
  std::vector<PLINT> opts, colours, styles, symbol_numbers;
  std::vector<PLFLT> widths, scales;
  std::vector<const char*> texts, symbols;
  for (const auto& e : entries) {
    opts.push_back(e.line ? PL_LEGEND_LINE : PL_LEGEND_SYMBOL);
    colours.push_back(e.colour);
    styles.push_back(e.style);
    widths.push_back(1.0);
    scales.push_back(0.8);
    symbol_numbers.push_back(1);
    texts.push_back(e.text.c_str());
    symbols.push_back("•");  // a filled circle
  }
  PLFLT w = 0, h = 0;
  plcol0(ink);
  pllegend(&w, &h, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX, PL_POSITION_RIGHT | PL_POSITION_TOP | PL_POSITION_INSIDE,
           0.02, 0.02, 0.08, page, ink, 1, 0, 0, n, opts.data(), 0.8, 0.65, 1.6, 0.0, colours.data(), texts.data(), nullptr,
           nullptr, nullptr, nullptr, colours.data(), styles.data(), widths.data(), colours.data(), scales.data(),
           symbol_numbers.data(), symbols.data());
}

void points_with_errors(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& e,
                        const std::vector<std::size_t>& which, PLINT colour) {
  std::vector<PLFLT> xs, ys, lo, hi;
  for (std::size_t i : which) {
    if (!std::isfinite(y[i])) continue;
    xs.push_back(x[i]);
    ys.push_back(y[i]);
    const double err = std::isfinite(e[i]) ? e[i] : 0.0;
    lo.push_back(y[i] - err);
    hi.push_back(y[i] + err);
  }
  if (xs.empty()) return;
  plcol0(colour);
  plerry(static_cast<PLINT>(xs.size()), xs.data(), lo.data(), hi.data());
  plschr(0.0, 1.8);  // the marker is a character: large enough to see at a column's width
  plstring(static_cast<PLINT>(xs.size()), xs.data(), ys.data(), "•");
  plschr(0.0, 0.9);
}

// ---------------------------------------------------------------------------------- figures

void draw_sweeps(const std::vector<SweepCurve>& runs) {
  Range x, y;
  for (const auto& r : runs) {
    for (std::size_t i = 0; i < r.frequency_hz.size(); ++i) {
      x.add(r.frequency_hz[i]);
      y.add(r.omega[i] + (std::isfinite(r.omega_err[i]) ? r.omega_err[i] : 0.0));
      y.add(r.omega[i] - (std::isfinite(r.omega_err[i]) ? r.omega_err[i] : 0.0));
    }
    if (r.f1_theory_hz) x.add(*r.f1_theory_hz);
  }
  y.add(0.0);
  const Range xr = x.padded(), yr = y.padded();
  frame(xr, yr, "f [Hz]", "#gw [rad/s]", runs.size() == 1 ? runs[0].label : "omega(f)");
  std::vector<LegendEntry> entries;
  const bool one = runs.size() == 1;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const SweepCurve& r = runs[k];
    const PLINT c = curve_colours[k % std::size(curve_colours)];
    if (r.f1_hz && r.f1_err_hz && one) band(*r.f1_hz - *r.f1_err_hz, *r.f1_hz + *r.f1_err_hz, yr, orange);
    if (r.f1_theory_hz) vertical_line(*r.f1_theory_hz, yr, one ? grey : c, 2);
    if (r.f2_hz && one) vertical_line(*r.f2_hz, yr, purple, 3);
    std::vector<std::string> kinds = one ? std::vector<std::string>{"frictional", "fluidized", "recovered"} : std::vector<std::string>{""};
    for (const auto& kind : kinds) {
      std::vector<std::size_t> which;
      for (std::size_t i = 0; i < r.frequency_hz.size(); ++i)
        if (kind.empty() || r.regime[i] == kind || (kind == "frictional" && r.regime[i].empty())) which.push_back(i);
      if (which.empty()) continue;
      const PLINT colour = one ? regime_colour(kind) : c;
      points_with_errors(r.frequency_hz, r.omega, r.omega_err, which, colour);
      entries.push_back({one ? kind : r.label, colour, false});
    }
  }
  if (one) {
    const SweepCurve& r = runs[0];
    char buf[96];
    if (r.f1_theory_hz) entries.push_back({"√(g/A)/2π", grey, true, 2});
    if (r.f1_hz) {
      std::snprintf(buf, sizeof buf, "f1 = %.1f ± %.1f Hz", *r.f1_hz, r.f1_err_hz.value_or(0.0));
      entries.push_back({buf, orange, true});
    }
    if (r.f2_hz) {
      std::snprintf(buf, sizeof buf, "f2 = %.1f ± %.1f Hz", *r.f2_hz, r.f2_err_hz.value_or(0.0));
      entries.push_back({buf, purple, true, 3});
    }
  } else {
    entries.push_back({"√(g/A)/2π (each run's colour)", grey, true, 2});
  }
  legend(entries);
}

void draw_spectrum(const plot::PointSpectrum& s, int point) {
  std::vector<PLFLT> lx, ly;
  Range x, y;
  for (std::size_t k = 0; k < s.frequency_hz.size() && k < s.power.size(); ++k) {
    if (!(s.frequency_hz[k] > 0.0) || !(s.power[k] > 0.0)) continue;  // log axes
    lx.push_back(std::log10(s.frequency_hz[k]));
    ly.push_back(std::log10(s.power[k]));
    x.add(lx.back());
    y.add(ly.back());
  }
  if (lx.empty()) throw std::invalid_argument("point " + std::to_string(point) + " has no spectrum to draw (no positive power)");
  char title[128];
  std::snprintf(title, sizeof title, "point %d: f = %.4g Hz%s%s", point, s.drive_hz, s.regime.empty() ? "" : ", ",
                s.regime.c_str());
  const Range xr{x.lo, x.hi}, yr = y.padded();
  frame(xr, yr, "frequency [Hz]", "#gDZ PSD [mm#u2#d/Hz]", title, 30);
  plcol0(blue);
  plline(static_cast<PLINT>(lx.size()), lx.data(), ly.data());
  std::vector<LegendEntry> entries{{"Welch PSD", blue, true}};
  const struct {
    double multiple;
    const char* name;
    PLINT colour;
    PLINT style;
  } lines[] = {{1, "f", red, 2}, {2, "2f", orange, 2}, {3, "3f", green, 2}, {0.5, "f/2", purple, 3}};
  for (const auto& l : lines) {
    const double at = std::log10(l.multiple * s.drive_hz);
    if (!(s.drive_hz > 0.0) || at < xr.lo || at > xr.hi) continue;
    vertical_line(at, yr, l.colour, l.style);
    entries.push_back({l.name, l.colour, true, l.style});
  }
  legend(entries);
}

void draw_log(const Series& s, int point) {
  if (s.t.size() < 2) throw std::invalid_argument("point " + std::to_string(point) + " has fewer than 2 valid " + s.name + " samples");
  Range x;
  for (double t : s.t) x.add(t);
  const bool theta = s.name == "theta";
  std::vector<double> v = s.v;
  if (!theta) std::transform(v.begin(), v.end(), v.begin(), [](double m) { return m * 1e3; });  // mm
  Range yr;
  for (double a : v) yr.add(a);
  char title[128];
  std::vector<LegendEntry> entries{{theta ? "#gh(t)" : "#gDZ(t)", blue, true}};
  std::optional<analysis::OmegaEstimate> fit;
  if (theta) {
    analysis::Series series;
    series.t = s.t;
    series.v = s.v;
    fit = analysis::estimate_omega(series, {});
    std::snprintf(title, sizeof title, "point %d: #gw = %.4g ± %.2g rad/s", point, fit->omega_rad_s, fit->stderr_rad_s);
  } else {
    std::snprintf(title, sizeof title, "point %d: top plate height", point);
  }
  frame(x.padded(0.0), yr.padded(), "t [s]", theta ? "#gh [rad]" : "#gDZ [mm]", title);
  plcol0(blue);
  plline(static_cast<PLINT>(s.t.size()), s.t.data(), v.data());
  if (fit && fit->ok) {
    // The fitted slope through the samples' mean.
    double tm = 0, vm = 0;
    for (std::size_t i = 0; i < s.t.size(); ++i) {
      tm += s.t[i];
      vm += s.v[i];
    }
    tm /= static_cast<double>(s.t.size());
    vm /= static_cast<double>(s.t.size());
    const PLFLT xs[2] = {s.t.front(), s.t.back()};
    const PLFLT ys[2] = {vm + fit->omega_rad_s * (xs[0] - tm), vm + fit->omega_rad_s * (xs[1] - tm)};
    plcol0(red);
    pllsty(2);
    plline(2, xs, ys);
    pllsty(1);
    entries.push_back({"fitted slope #gw", red, true, 2});
  }
  legend(entries);
}

void draw_sim_panel(const plot::SimSeries& sim, const std::vector<std::string>& names, const char* ylabel, const char* title) {
  Range x, y;
  std::vector<const Series*> present;
  for (const auto& n : names) {
    if (const Series* s = sim.find(n)) {
      present.push_back(s);
      for (std::size_t i = 0; i < s->t.size(); ++i) {
        x.add(s->t[i]);
        y.add(s->v[i]);
      }
    }
  }
  if (present.empty()) return;
  frame(x.padded(0.0), y.padded(), "t [t#d0#u]", ylabel, title);
  std::vector<LegendEntry> entries;
  for (std::size_t k = 0; k < present.size(); ++k) {
    const PLINT c = curve_colours[k % std::size(curve_colours)];
    plcol0(c);
    plline(static_cast<PLINT>(present[k]->t.size()), present[k]->t.data(), present[k]->v.data());
    entries.push_back({present[k]->name + " [" + present[k]->units + "]", c, true});
  }
  legend(entries);
}

void draw_sim(const plot::SimSeries& sim) {
  draw_sim_panel(sim, {"probe_vx"}, "v [d/t#d0#u]", "probe velocity");
  draw_sim_panel(sim, {"top_z", "vane_theta"}, "z [d]", "top plate height");
  draw_sim_panel(sim, {"e_tra_per_grain", "e_rot_per_grain"}, "E per grain [m d#u2#d/t#d0#u#u2#d]", "energies");
}

// --------------------------------------------------------------------------------- the command

struct PlotOptions {
  std::vector<std::string> inputs;
  std::string what = "sweep";
  std::optional<int> point;
  std::string out;
};

// A run file given by path, or by id through the daemon (run.get says where its file is).
std::string resolve_input(const std::string& input, const GlobalOptions& g) {
  if (std::filesystem::exists(input)) return input;
  RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
  const auto run = client.call("run.get", {{"id", input}});
  const std::string file = run.value("file", "");
  if (file.empty() || !std::filesystem::exists(file)) {
    throw std::invalid_argument("run " + input + " has no file on this machine ('" + file + "'): plot its .h5 file by path");
  }
  return file;
}

int run_plot(const PlotOptions& o, const GlobalOptions& g) {
  std::vector<std::string> files;
  for (const auto& in : o.inputs) files.push_back(resolve_input(in, g));
  if (plot::is_sim_output(files.front())) {
    const plot::SimSeries sim = plot::read_sim(files.front());
    Figure fig(o.out, 3);
    draw_sim(sim);
  } else if (o.what == "sweep") {
    std::vector<SweepCurve> runs;
    for (const auto& f : files) runs.push_back(plot::read_sweep(f));
    Figure fig(o.out, 1);
    draw_sweeps(runs);
  } else {
    if (files.size() > 1) throw std::invalid_argument("--what " + o.what + " draws one run's point: give one file");
    const auto points = plot::run_points(files.front());
    if (points.empty()) throw std::invalid_argument(files.front() + " holds no points");
    const int point = o.point.value_or(points[points.size() / 2]);
    if (o.what == "spectrum") {
      const plot::PointSpectrum s = plot::read_spectrum(files.front(), point);
      Figure fig(o.out, 1);
      draw_spectrum(s, point);
    } else {
      const Series s = plot::read_point_log(files.front(), point, o.what);
      Figure fig(o.out, 1);
      draw_log(s, point);
    }
  }
  if (!std::filesystem::exists(o.out) || std::filesystem::file_size(o.out) == 0) {
    throw std::runtime_error("PLplot wrote nothing to " + o.out + " (is plplot-driver-cairo installed?)");
  }
  std::cout << "wrote " << o.out << "\n";
  return exit_code::ok;
}

}  // namespace

void add_plot_command(CLI::App& app, GlobalOptions& g, int& exit_code) {
  auto o = std::make_shared<PlotOptions>();
  auto* cmd = app.add_subcommand("plot", "draw a run (omega(f), a point's spectrum, theta or Delta Z) or rheovane-sim output to PNG, SVG or PDF");
  cmd->add_option("RUN", o->inputs, "run files (.h5) or run ids; several overlay their omega(f); or one rheovane-sim --out file")
      ->required();
  cmd->add_option("--what", o->what, "sweep, spectrum, theta or dz")->check(CLI::IsMember({"sweep", "spectrum", "theta", "dz"}));
  cmd->add_option("--point", o->point, "the point for spectrum, theta, dz (default: the middle one)")->check(CLI::NonNegativeNumber);
  cmd->add_option("-o,--out", o->out, "the figure: FILE.png, FILE.svg or FILE.pdf")->required();
  cmd->callback([o, &g, &exit_code] {
    exit_code = guarded([&] {
      try {
        return run_plot(*o, g);
      } catch (const H5Error& e) {
        throw std::invalid_argument(e.what());
      }
    });
  });
}

}  // namespace rheovane::cli
