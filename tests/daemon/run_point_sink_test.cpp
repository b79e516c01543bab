// RunPointSink: the acquisition loop's records paired with the sweep's summaries by point index,
// outside the loop. What the run file gets for each point is the summary of that point with the
// samples and spectrum of that point's window, whatever order the two come in.
#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "rheovane/daemon/run_point_sink.hpp"

using namespace rheovane;
using namespace rheovane::daemon;

namespace {

PointSummary summary(int index, double f_hz, PointStatus status, const std::string& message = "") {
  PointSummary s;
  s.index = index;
  s.frequency_hz = f_hz;
  s.status = status;
  s.message = message;
  return s;
}

// A record as the loop's storage thread gives it: `n` theta samples and 3n dz samples stamped
// from `t0`, one flagged invalid, and the window's spectrum.
acq::PointRecord record(int index, double t0, std::size_t n) {
  acq::PointRecord r;
  r.index = index;
  r.has_window = true;
  for (std::size_t i = 0; i < n; ++i) {
    r.samples[0].t.push_back(t0 + static_cast<double>(i) * 5e-3);
    r.samples[0].v.push_back(0.1 * static_cast<double>(i));
    r.samples[0].valid.push_back(i == 1 ? 0 : 1);
  }
  for (std::size_t i = 0; i < 3 * n; ++i) {
    r.samples[1].t.push_back(t0 + static_cast<double>(i) * 6.7e-4);
    r.samples[1].v.push_back(1e-6);
    r.samples[1].valid.push_back(1);
  }
  acq::PointAnalysis a;
  a.index = index;
  a.theta_count = n;
  a.dz_count = 3 * n;
  a.spectrum.frequency_hz = {0.0, 1.0, 2.0};
  a.spectrum.power = {t0, t0, t0};  // tells whose spectrum it is
  r.analysis = a;
  return r;
}

acq::PointRecord without_window(int index) {
  acq::PointRecord r;
  r.index = index;
  r.has_window = false;
  return r;
}

}  // namespace

TEST(RunPointSink, PairsEachRecordWithTheSummaryOfItsIndexWhateverTheOrder) {
  std::vector<PointResult> written;
  RunPointSink sink([&](const PointResult& p) { written.push_back(p); });
  // Point 0 measured; point 1 stalled with a refused setpoint (no window); the sweep is aborted
  // during point 2, whose window is given up; point 3 never comes.
  sink.expect(summary(0, 40.0, PointStatus::ok));
  PointSummary failed = summary(1, 60.0, PointStatus::failed, "shaker: no calibration at 60 Hz");
  failed.stalled = true;
  sink.expect(failed);
  sink.expect(summary(2, 80.0, PointStatus::aborted, "sweep aborted before this point's samples were analysed"));
  EXPECT_EQ(sink.pending(), 3u);

  // Storage writes a point once its window's records are complete: the window-less one first.
  sink.write_point(without_window(1));
  sink.write_point(record(0, 10.0, 20));
  sink.write_point(without_window(2));
  ASSERT_EQ(written.size(), 3u);
  EXPECT_EQ(sink.pending(), 0u);

  const PointResult& p1 = written[0];
  EXPECT_EQ(p1.summary.index, 1);
  EXPECT_EQ(p1.summary.status, PointStatus::failed);
  EXPECT_EQ(p1.summary.message, "shaker: no calibration at 60 Hz");
  EXPECT_TRUE(p1.summary.stalled);
  EXPECT_TRUE(p1.theta.t.empty() && p1.dz.t.empty()) << "a point without window is written without samples";
  EXPECT_TRUE(p1.spectrum.frequency_hz.empty());

  const PointResult& p0 = written[1];
  EXPECT_EQ(p0.summary.index, 0);
  EXPECT_DOUBLE_EQ(p0.summary.frequency_hz, 40.0);
  EXPECT_EQ(p0.summary.status, PointStatus::ok);
  ASSERT_EQ(p0.theta.size(), 20u);
  ASSERT_EQ(p0.dz.size(), 60u);
  EXPECT_DOUBLE_EQ(p0.theta.t.front(), 10.0);
  EXPECT_EQ(p0.theta.valid[1], 0) << "the valid flags travel with the samples";
  EXPECT_EQ(p0.spectrum.power, (std::vector<double>{10.0, 10.0, 10.0}));

  const PointResult& p2 = written[2];
  EXPECT_EQ(p2.summary.index, 2);
  EXPECT_EQ(p2.summary.status, PointStatus::aborted);
  EXPECT_TRUE(p2.theta.t.empty() && p2.dz.t.empty());
}

TEST(RunPointSink, ARecordWithoutASummaryIsRefusedAndNothingIsWritten) {
  std::vector<PointResult> written;
  RunPointSink sink([&](const PointResult& p) { written.push_back(p); });
  sink.expect(summary(0, 40.0, PointStatus::ok));
  try {
    sink.write_point(record(5, 1.0, 4));
    FAIL() << "a record of a point the sweep never summarised was written";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("point 5"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(written.empty());
  // The summary that was there still waits for its own record, and a record is paired once.
  sink.write_point(record(0, 2.0, 4));
  ASSERT_EQ(written.size(), 1u);
  EXPECT_EQ(written[0].summary.index, 0);
  EXPECT_THROW(sink.write_point(record(0, 3.0, 4)), std::runtime_error);
  EXPECT_EQ(written.size(), 1u);
}

TEST(RunPointSink, AFailedWriteDoesNotShiftTheNextPointsPairing) {
  // The run file refuses a write (a full disk): the error reaches the loop (storage_error) and
  // the next point is still written with its own summary.
  std::vector<PointResult> written;
  bool refuse = true;
  RunPointSink sink([&](const PointResult& p) {
    if (refuse) throw std::runtime_error("HDF5: disk full");
    written.push_back(p);
  });
  sink.expect(summary(0, 40.0, PointStatus::ok));
  sink.expect(summary(1, 60.0, PointStatus::ok));
  EXPECT_THROW(sink.write_point(record(0, 1.0, 4)), std::runtime_error);
  refuse = false;
  sink.write_point(record(1, 2.0, 4));
  ASSERT_EQ(written.size(), 1u);
  EXPECT_EQ(written[0].summary.index, 1);
  EXPECT_DOUBLE_EQ(written[0].theta.t.front(), 2.0);
}
