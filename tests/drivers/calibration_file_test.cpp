// The shaker calibration file (drivers/calibration_table.hpp): what a calibration writes is what
// the driver reads back, the write is atomic (no half file under the name), and a bad file is
// refused naming the file and the row.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "rheovane/drivers/calibration_table.hpp"

using namespace rheovane::drivers;

namespace {

std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("rheovane-calfile-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace

TEST(CalibrationFile, WhatIsWrittenIsReadBackWithUncertaintyAndDate) {
  const auto dir = temp_dir("roundtrip");
  CalibrationFile f;
  f.table = CalibrationTable({{100.0, 0.0101, 0.0002}, {200.0, 0.0123456789, 0.0003}, {400.0, 0.025, 0.001}});
  f.date = "2026-12-17T03:00:00.000Z";
  f.method = "vane off, \"quoted\" method";
  write_calibration_file(dir / "cal.toml", f);
  EXPECT_FALSE(std::filesystem::exists(dir / "cal.toml.tmp")) << "the temporary file is renamed, not left";
  const CalibrationFile back = read_calibration_file(dir / "cal.toml");
  EXPECT_EQ(back.date, f.date);
  EXPECT_EQ(back.method, f.method);
  ASSERT_EQ(back.table.points().size(), 3u);
  EXPECT_NEAR(back.table.points()[1].mm_per_vpp, 0.0123456789, 1e-12);
  EXPECT_DOUBLE_EQ(back.table.points()[2].uncertainty_mm_per_vpp, 0.001);
  EXPECT_DOUBLE_EQ(*back.table.mm_per_vpp(300.0), 0.5 * (0.0123456789 + 0.025));
  EXPECT_FALSE(back.table.mm_per_vpp(500.0)) << "no calibration outside the measured band";
  // A second calibration replaces the first whole.
  f.table = CalibrationTable({{50.0, 0.01, 0.0}, {60.0, 0.01, 0.0}});
  write_calibration_file(dir / "cal.toml", f);
  EXPECT_EQ(read_calibration_file(dir / "cal.toml").table.points().size(), 2u);
  std::filesystem::remove_all(dir);
}

TEST(CalibrationFile, ABadFileIsRefusedNamingFileAndRow) {
  const auto dir = temp_dir("bad");
  auto write = [&](const std::string& text) {
    std::ofstream(dir / "cal.toml") << text;
    try {
      (void)read_calibration_file(dir / "cal.toml");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::string e = write("points = [[100, 0.01, 0.0], [\"x\", 0.01]]\n");
  EXPECT_NE(e.find("cal.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("points[1]"), std::string::npos) << e;
  e = write("date = \"x\"\n");
  EXPECT_NE(e.find("no 'points'"), std::string::npos) << e;
  e = write("points = [[200, 0.01, 0], [100, 0.01, 0]]\n");
  EXPECT_NE(e.find("strictly increasing"), std::string::npos) << e;
  e = write("points = [[100, 0.01\n");
  EXPECT_NE(e.find("rheovane calibrate"), std::string::npos) << e;
  std::filesystem::remove_all(dir);
}
