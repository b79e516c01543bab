#pragma once
// What `rheovane plot` draws, read from the files rheovane writes: a run's omega(f) with its
// errors, regimes and transitions; one point's spectrum, theta(t) or Delta Z(t); and the time
// series of a rheovane-sim output file. Pure reading (no drawing), so it is tested apart.
#include <optional>
#include <string>
#include <vector>

namespace rheovane::cli::plot {

struct SweepCurve {
  std::string label;  // "steel, A = 0.026 mm (run-...)"
  double amplitude_mm = 0.0;
  std::vector<double> frequency_hz, omega, omega_err;
  std::vector<std::string> regime;
  std::optional<double> f1_hz, f1_err_hz, f_max_hz, f2_hz, f2_err_hz, f1_theory_hz;
};

struct Series {
  std::string name, units;
  std::vector<double> t, v;
};

struct PointSpectrum {
  double drive_hz = 0.0;
  std::string regime;
  std::vector<double> frequency_hz, power;  // power in mm^2/Hz
};

struct SimSeries {
  std::string scene;
  std::vector<Series> columns;  // every observable of /entry/data against its time
  [[nodiscard]] const Series* find(const std::string& name) const;
};

// Throws H5Error (h5_file.hpp) naming what is missing.
bool is_sim_output(const std::string& path);
SweepCurve read_sweep(const std::string& path);
PointSpectrum read_spectrum(const std::string& path, int point);
Series read_point_log(const std::string& path, int point, const std::string& log);  // "theta" or "dz"
SimSeries read_sim(const std::string& path);
// The points a run file holds, in order.
std::vector<int> run_points(const std::string& path);

}  // namespace rheovane::cli::plot
