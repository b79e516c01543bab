#pragma once
// Shaker chain calibration: plate displacement amplitude per generator volt (mm per Vpp) as
// a function of frequency, measured on the rig and kept in the config. Linear interpolation
// between points; outside the measured band there is no calibration, so no setpoint.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace rheovane::drivers {

struct CalibrationPoint {
  double frequency_hz = 0.0;
  double mm_per_vpp = 0.0;
  double uncertainty_mm_per_vpp = 0.0;  // standard error of the measurement; 0 when typed in
};

class CalibrationTable {
 public:
  CalibrationTable() = default;
  // Throws std::invalid_argument when points are unsorted, duplicated, non-positive or empty.
  explicit CalibrationTable(std::vector<CalibrationPoint> points);

  [[nodiscard]] std::optional<double> mm_per_vpp(double frequency_hz) const;
  [[nodiscard]] std::optional<double> vpp_for(double frequency_hz, double amplitude_mm) const;
  [[nodiscard]] std::optional<double> amplitude_mm(double frequency_hz, double vpp) const;
  [[nodiscard]] double min_hz() const { return points_.empty() ? 0.0 : points_.front().frequency_hz; }
  [[nodiscard]] double max_hz() const { return points_.empty() ? 0.0 : points_.back().frequency_hz; }
  [[nodiscard]] bool empty() const { return points_.empty(); }
  [[nodiscard]] const std::vector<CalibrationPoint>& points() const { return points_; }

 private:
  std::vector<CalibrationPoint> points_;
};

// The table as a calibration run measured it, in the file the config points to
// ([rig.shaker] calibration_file). TOML:
//   date = "2026-12-17T02:50:00.000Z"   # when it was measured (UTC)
//   method = "..."                       # how (what drove the shaker, what measured the plate)
//   points = [[frequency_hz, mm_per_vpp, uncertainty_mm_per_vpp], ...]
struct CalibrationFile {
  CalibrationTable table;
  std::string date;
  std::string method;
};

// Throws std::invalid_argument naming the file and what is wrong with it.
CalibrationFile read_calibration_file(const std::filesystem::path& path);
// Written atomically: a temporary file beside it, flushed to disk, then renamed over it, so the
// config never points at half a table. Throws std::runtime_error naming the path on failure.
void write_calibration_file(const std::filesystem::path& path, const CalibrationFile& file);

}  // namespace rheovane::drivers
