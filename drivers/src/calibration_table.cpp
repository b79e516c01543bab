#include "rheovane/drivers/calibration_table.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <toml++/toml.h>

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

namespace {

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

void sync_fd_path(const std::filesystem::path& p, int flags) {
  const int fd = ::open(p.c_str(), flags | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

}  // namespace

CalibrationFile read_calibration_file(const std::filesystem::path& path) {
  const std::string where = "shaker calibration file " + path.string();
  toml::table t;
  try {
    t = toml::parse_file(path.string());
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(where + ": " + std::string(e.description()) +
                                " (write it with `rheovane calibrate`, or fix the TOML)");
  } catch (const std::exception& e) {
    throw std::invalid_argument(where + ": " + e.what());
  }
  CalibrationFile f;
  f.date = t["date"].value_or(std::string());
  f.method = t["method"].value_or(std::string());
  std::vector<CalibrationPoint> points;
  const toml::array* rows = t["points"].as_array();
  if (!rows) throw std::invalid_argument(where + ": no 'points' array of [frequency_hz, mm_per_vpp, uncertainty]");
  for (std::size_t i = 0; i < rows->size(); ++i) {
    const toml::array* r = (*rows)[i].as_array();
    auto num = [&](std::size_t k) { return r && r->size() > k ? (*r)[k].value<double>() : std::nullopt; };
    if (!num(0) || !num(1)) {
      throw std::invalid_argument(where + ": points[" + std::to_string(i) + "] must be [frequency_hz, mm_per_vpp, uncertainty]");
    }
    points.push_back({*num(0), *num(1), num(2).value_or(0.0)});
  }
  try {
    f.table = CalibrationTable(std::move(points));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(where + ": " + e.what());
  }
  return f;
}

void write_calibration_file(const std::filesystem::path& path, const CalibrationFile& file) {
  std::ostringstream os;
  os.precision(10);
  os << "# Shaker calibration: plate displacement amplitude per generator Vpp, measured on the rig.\n"
     << "# Written by rheovaned's calibration; the config points here ([rig.shaker] calibration_file).\n"
     << "date = " << quoted(file.date) << "\n"
     << "method = " << quoted(file.method) << "\n"
     << "# [frequency_hz, mm_per_vpp, uncertainty_mm_per_vpp]\n"
     << "points = [\n";
  for (const auto& p : file.table.points())
    os << "  [" << p.frequency_hz << ", " << p.mm_per_vpp << ", " << p.uncertainty_mm_per_vpp << "],\n";
  os << "]\n";
  if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path());
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << os.str();
    out.flush();
    if (!out) throw std::runtime_error("shaker calibration: cannot write " + tmp.string());
  }
  sync_fd_path(tmp, O_RDONLY);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error("shaker calibration: cannot rename " + tmp.string() + " to " + path.string() + ": " + ec.message());
  sync_fd_path(path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path(), O_RDONLY | O_DIRECTORY);
}

}  // namespace rheovane::drivers
