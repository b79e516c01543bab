#include "rheovane/drivers/calibration_table.hpp"

#include <cmath>
#include <stdexcept>

namespace rheovane::drivers {

CalibrationTable::CalibrationTable(std::vector<CalibrationPoint> points) : points_(std::move(points)) {
  if (points_.empty()) throw std::invalid_argument("shaker calibration table is empty: add [[shaker.calibration]] rows");
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const auto& p = points_[i];
    if (!(p.frequency_hz > 0.0) || !(p.mm_per_vpp > 0.0) || !std::isfinite(p.frequency_hz) || !std::isfinite(p.mm_per_vpp))
      throw std::invalid_argument("shaker calibration row " + std::to_string(i) +
                                  ": frequency_hz and mm_per_vpp must be positive numbers");
    if (i > 0 && !(p.frequency_hz > points_[i - 1].frequency_hz))
      throw std::invalid_argument("shaker calibration row " + std::to_string(i) +
                                  ": frequencies must be strictly increasing");
  }
}

std::optional<double> CalibrationTable::mm_per_vpp(double f) const {
  if (points_.empty() || !std::isfinite(f) || f < min_hz() || f > max_hz()) return std::nullopt;
  if (points_.size() == 1) return points_.front().mm_per_vpp;
  std::size_t hi = 1;
  while (hi < points_.size() - 1 && points_[hi].frequency_hz < f) ++hi;
  const auto& a = points_[hi - 1];
  const auto& b = points_[hi];
  double w = (f - a.frequency_hz) / (b.frequency_hz - a.frequency_hz);
  return a.mm_per_vpp + w * (b.mm_per_vpp - a.mm_per_vpp);
}

std::optional<double> CalibrationTable::vpp_for(double f, double amplitude_mm) const {
  auto k = mm_per_vpp(f);
  if (!k) return std::nullopt;
  return amplitude_mm / *k;
}

std::optional<double> CalibrationTable::amplitude_mm(double f, double vpp) const {
  auto k = mm_per_vpp(f);
  if (!k) return std::nullopt;
  return vpp * *k;
}

}  // namespace rheovane::drivers
