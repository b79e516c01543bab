#pragma once
// Shaker chain calibration: plate displacement amplitude per generator volt (mm per Vpp) as
// a function of frequency, measured on the rig and kept in the config. Linear interpolation
// between points; outside the measured band there is no calibration, so no setpoint.
#include <optional>
#include <string>
#include <vector>

namespace rheovane::drivers {

struct CalibrationPoint {
  double frequency_hz = 0.0;
  double mm_per_vpp = 0.0;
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

}  // namespace rheovane::drivers
