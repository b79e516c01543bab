#include <gtest/gtest.h>

#include <hdf5.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

#include "harness.hpp"
#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/welch.hpp"
#include "rheovane/daemon/h5.hpp"
#include "rheovane/daemon/run_point_sink.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"

using namespace acqtest;
using rheovane::daemon::SweepEngine;
using rheovane::daemon::SweepPlan;
using Clock = std::chrono::steady_clock;

namespace {

struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name)
      : path(std::filesystem::temp_directory_path() / ("rheovane-acq-" + name + "-" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

analysis::Series read_log(hid_t point, const std::string& name) {
  daemon::h5::Handle g = daemon::h5::open_group(point, name);
  analysis::Series s;
  s.t = daemon::h5::read_doubles(g.id(), "time");
  s.v = daemon::h5::read_doubles(g.id(), "value");
  s.valid.resize(s.t.size());
  daemon::h5::Handle d(H5Dopen2(g.id(), "valid", H5P_DEFAULT), H5Dclose);
  if (!s.valid.empty()) H5Dread(d.id(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, s.valid.data());
  return s;
}

// The batch spectrum of a stored Delta Z record, as the skeleton computed it: flagged samples
// hold the last valid value, the rate comes from the record's own stamps.
analysis::Spectrum batch_spectrum(const analysis::Series& dz, std::size_t nperseg) {
  std::vector<double> mm;
  double last = 0.0;
  bool have = false;
  for (std::size_t i = 0; i < dz.size(); ++i) {
    if (dz.is_valid(i) && std::isfinite(dz.v[i])) {
      last = dz.v[i] * 1e3;
      have = true;
    }
    if (have) mm.push_back(last);
  }
  if (mm.size() < 8) return {};
  analysis::WelchOptions o;
  o.fs = static_cast<double>(dz.size() - 1) / (dz.t.back() - dz.t.front());
  o.nperseg = std::min(nperseg, mm.size());
  return analysis::welch(mm, o);
}

SweepPlan plan_of(std::vector<double> f, double dwell, double settle) {
  SweepPlan p;
  p.amplitude_m = 0.026e-3;
  p.frequencies_hz = std::move(f);
  p.dwell_s = dwell;
  p.settle_s = settle;
  return p;
}

void expect_no_drops(const acq::AcquisitionLoop& loop) {
  for (auto s : {acq::StreamId::theta, acq::StreamId::dz}) {
    const auto& c = loop.counters(s);
    EXPECT_EQ(c.lost.load(), 0u);
    EXPECT_EQ(c.out_of_order.load(), 0u);
    EXPECT_EQ(c.late.load(), 0u);
    EXPECT_GT(c.read.load(), 0u);
  }
}

}  // namespace

TEST(AcquisitionLoop, LiveOmegaAndSpectrumEqualTheBatchAnalysisOfTheStoredSamples) {
  TempDir dir("live-batch");
  auto rig = surrogate("[faults]\ninvalid_angle_probability = 0.02\ninvalid_laser_probability = 0.01\n");
  daemon::RunStore store(dir.path);
  SweepEngine engine(*rig, store, "test", [](const std::string&, const daemon::json&) {});
  ASSERT_TRUE(engine.start(plan_of({70, 150, 320}, 2.0, 1.0), {"t", "in-process"}));
  engine.join();
  const daemon::json st = engine.status();
  ASSERT_EQ(st["run"]["state"], "complete") << st.dump();
  expect_no_drops(engine.acquisition());

  daemon::h5::Handle f = daemon::h5::open_file_readonly(st["run"]["file"].get<std::string>());
  daemon::h5::Handle points = daemon::h5::open_group(f.id(), "entry/points");
  const auto names = daemon::h5::child_names(points.id());
  ASSERT_EQ(names.size(), 3u);
  for (std::size_t i = 0; i < names.size(); ++i) {
    daemon::h5::Handle p = daemon::h5::open_group(points.id(), names[i]);
    const analysis::Series theta = read_log(p.id(), "theta");
    const analysis::Series dz = read_log(p.id(), "dz");
    const daemon::json& summary = st["run"]["points"][i];
    ASSERT_EQ(theta.size(), summary["theta_samples"].get<std::size_t>());
    EXPECT_EQ(theta.size(), 400u);  // (t0, t0 + 2 s] at 200 Hz
    EXPECT_EQ(dz.size(), 3000u);    // at 1500 Hz

    const analysis::OmegaEstimate batch = analysis::estimate_omega(theta);
    const double live = *daemon::h5::read_attr_double(p.id(), "omega_rad_s");
    const double live_err = *daemon::h5::read_attr_double(p.id(), "omega_err_rad_s");
    EXPECT_NEAR(live, batch.omega_rad_s, 1e-9 * std::max(1.0, std::abs(batch.omega_rad_s))) << names[i];
    EXPECT_NEAR(live_err, batch.stderr_rad_s, 1e-9 * std::max(1e-3, batch.stderr_rad_s)) << names[i];

    daemon::h5::Handle sg = daemon::h5::open_group(p.id(), "spectrum");
    const std::vector<double> freq = daemon::h5::read_doubles(sg.id(), "frequency");
    const std::vector<double> power = daemon::h5::read_doubles(sg.id(), "power");
    const analysis::Spectrum b = batch_spectrum(dz, 1024);
    ASSERT_EQ(freq.size(), b.frequency_hz.size()) << names[i];
    ASSERT_FALSE(freq.empty());
    double worst = 0.0;
    for (std::size_t k = 0; k < freq.size(); ++k) {
      EXPECT_NEAR(freq[k], b.frequency_hz[k], 1e-9 * std::max(1.0, b.frequency_hz[k]));
      worst = std::max(worst, std::abs(power[k] - b.power[k]) / std::max(b.power[k], 1e-300));
    }
    EXPECT_LT(worst, 1e-8) << names[i] << ": worst relative PSD difference";
  }
}

TEST(AcquisitionLoop, SoakWithInjectedBurstsLosesNothingAndKeepsOrder) {
  // Fast sensors (4 kHz encoder, 20 kHz laser), delivered in bursts of 0.3 s of samples (6000
  // laser samples at once, three times the reader's batch), over a 12-point sweep.
  TempDir dir("soak");
  BurstyRig rig(surrogate("[sensors]\nencoder_rate_hz = 4000\nlaser_rate_hz = 20000\n"), 0.3);
  daemon::RunStore store(dir.path);
  acq::LoopOptions o;
  o.settle.stationary_test = false;
  SweepEngine engine(rig, store, "soak", [](const std::string&, const daemon::json&) {}, o);
  std::vector<double> f;
  for (int i = 0; i < 12; ++i) f.push_back(60.0 + 25.0 * i);
  const auto t0 = Clock::now();
  ASSERT_TRUE(engine.start(plan_of(f, 1.0, 0.5), {"t", "in-process"}));
  engine.join();
  EXPECT_LT(Clock::now() - t0, std::chrono::seconds(60));
  const daemon::json st = engine.status();
  ASSERT_EQ(st["run"]["state"], "complete") << st.dump();
  expect_no_drops(engine.acquisition());

  daemon::h5::Handle file = daemon::h5::open_file_readonly(st["run"]["file"].get<std::string>());
  daemon::h5::Handle points = daemon::h5::open_group(file.id(), "entry/points");
  const auto names = daemon::h5::child_names(points.id());
  ASSERT_EQ(names.size(), f.size());
  for (const auto& n : names) {
    daemon::h5::Handle p = daemon::h5::open_group(points.id(), n);
    const double w0 = *daemon::h5::read_attr_double(p.id(), "acquisition_start_s");
    for (const auto& [stream, rate] : {std::pair{"theta", 4000.0}, std::pair{"dz", 20000.0}}) {
      const analysis::Series s = read_log(p.id(), stream);
      EXPECT_NEAR(static_cast<double>(s.size()), rate * 1.0, 1.0) << n << " " << stream;
      EXPECT_TRUE(std::is_sorted(s.t.begin(), s.t.end(), std::less_equal<>()) &&
                  std::adjacent_find(s.t.begin(), s.t.end()) == s.t.end())
          << n << " " << stream << ": stamps must increase strictly";
      // Nothing missing inside the window: consecutive stamps one sample period apart.
      double worst_gap = 0.0;
      for (std::size_t i = 1; i < s.size(); ++i) worst_gap = std::max(worst_gap, s.t[i] - s.t[i - 1]);
      EXPECT_LT(worst_gap, 1.5 / rate) << n << " " << stream;
      // ... nor at its ends: the window is (t0, t0 + 1 s].
      ASSERT_FALSE(s.t.empty());
      EXPECT_GT(s.t.front(), w0);
      EXPECT_LE(s.t.front() - w0, 1.0 / rate + 1e-9) << n << " " << stream;
      EXPECT_LT(w0 + 1.0 - s.t.back(), 1.0 / rate + 1e-9) << n << " " << stream;
    }
  }
}

TEST(AcquisitionLoop, AStalledSubscriberNeverBlocksAcquisition) {
  TempDir dir("stalled");
  auto rig = surrogate();
  daemon::RunStore store(dir.path);
  SweepEngine engine(*rig, store, "test", [](const std::string&, const daemon::json&) {});
  // The subscriber takes the first frame and then never returns (until the test lets it go).
  std::mutex m;
  std::condition_variable cv;
  bool release = false;
  std::atomic<int> entered{0};
  engine.acquisition().set_publisher([&](acq::LiveFrame&&) {
    ++entered;
    std::unique_lock lock(m);
    cv.wait_for(lock, std::chrono::seconds(30), [&] { return release; });
  });
  struct Release {
    std::function<void()> f;
    ~Release() { f(); }
  } releaser{[&] {
    std::lock_guard lock(m);
    release = true;
    cv.notify_all();
  }};
  const auto t0 = Clock::now();
  ASSERT_TRUE(engine.start(plan_of({80, 120, 160, 200, 240, 280}, 2.0, 1.0), {"t", "in-process"}));
  engine.join();
  EXPECT_LT(Clock::now() - t0, std::chrono::seconds(20));
  const daemon::json st = engine.status();
  ASSERT_EQ(st["run"]["state"], "complete") << st.dump();
  EXPECT_EQ(entered.load(), 1);
  // The policy: live frames are dropped (and counted); storage and analysis lose nothing and
  // the readers never had to wait.
  EXPECT_GT(engine.acquisition().live_dropped(), 0u);
  expect_no_drops(engine.acquisition());
  for (auto s : {acq::StreamId::theta, acq::StreamId::dz}) {
    EXPECT_EQ(engine.acquisition().counters(s).backpressure_waits.load(), 0u);
  }
  for (const auto& p : st["run"]["points"]) {
    EXPECT_EQ(p["theta_samples"].get<int>(), 400);
    EXPECT_EQ(p["dz_samples"].get<int>(), 3000);
  }
}

TEST(AcquisitionLoop, AThrottledStorageWriterNeverBlocksAcquisition) {
  auto rig = surrogate();
  acq::LoopOptions o;
  acq::AcquisitionLoop loop(rig->clock(), rig->angle(), rig->displacement(), o);
  loop.start();
  RecordingSink sink(std::chrono::milliseconds(400));  // a disk far slower than the sweep
  loop.begin_run(&sink, 1024, o.settle);
  const std::vector<double> f{80, 120, 160, 200, 240};
  const auto results = mini_sweep(*rig, loop, f, 0.5, 2.0);
  ASSERT_EQ(results.size(), f.size());
  for (const auto& r : results) loop.store_point(r.index, r);
  // Acquisition and analysis finished while storage was still writing: observed as points not
  // yet stored (not as a wall-clock bound, which a loaded machine breaks).
  EXPECT_LT(loop.points_stored(), f.size());
  ASSERT_TRUE(loop.end_run(f.size(), std::chrono::seconds(20)));
  expect_no_drops(loop);
  for (auto s : {acq::StreamId::theta, acq::StreamId::dz}) EXPECT_EQ(loop.counters(s).backpressure_waits.load(), 0u);
  std::lock_guard lock(sink.m);
  ASSERT_EQ(sink.points.size(), f.size());
  for (std::size_t i = 0; i < sink.points.size(); ++i) {
    const acq::PointRecord& p = sink.points[i];
    EXPECT_EQ(p.index, static_cast<int>(i)) << "written in the order released";
    EXPECT_TRUE(p.has_window);
    // (t0, t0 + 2 s]: 400 and 3000 samples, give or take the one a rounded boundary decides.
    EXPECT_NEAR(static_cast<double>(theta_of(p).size()), 400.0, 1.0);
    EXPECT_NEAR(static_cast<double>(dz_of(p).size()), 3000.0, 1.0);
    ASSERT_TRUE(p.analysis);
    EXPECT_EQ(theta_of(p).size(), p.analysis->theta_count) << "storage and analysis cut the same window";
    EXPECT_EQ(dz_of(p).size(), p.analysis->dz_count);
    EXPECT_EQ(theta_of(p).valid.size(), theta_of(p).size()) << "a valid flag per sample";
    EXPECT_FALSE(p.analysis->spectrum.frequency_hz.empty());
  }
}

// A sink whose write blocks until released: a storage device that hangs.
class StuckSink final : public acq::PointSink {
 public:
  void write_point(acq::PointRecord&&) override {
    std::unique_lock lock(m_);
    entered_ = true;
    cv_.notify_all();
    cv_.wait(lock, [&] { return released_; });
  }
  bool wait_entered(std::chrono::milliseconds timeout) {
    std::unique_lock lock(m_);
    return cv_.wait_for(lock, timeout, [&] { return entered_; });
  }
  void release() {
    std::lock_guard lock(m_);
    released_ = true;
    cv_.notify_all();
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  bool entered_ = false, released_ = false;
};

TEST(AcquisitionLoop, EndRunReportsAWriteStillUnderWaySoTheFileIsNotClosedUnderIt) {
  auto rig = surrogate();
  acq::LoopOptions o;
  acq::AcquisitionLoop loop(rig->clock(), rig->angle(), rig->displacement(), o);
  loop.start();
  StuckSink sink;
  loop.begin_run(&sink, 1024, o.settle);
  loop.store_point(0, std::nullopt, /*has_window=*/false);  // written alone, straight away
  ASSERT_TRUE(sink.wait_entered(std::chrono::seconds(5)));
  const auto t0 = Clock::now();
  EXPECT_FALSE(loop.end_run(1, std::chrono::milliseconds(200)));
  EXPECT_LT(Clock::now() - t0, std::chrono::seconds(2)) << "bounded: never hangs on a stuck disk";
  EXPECT_TRUE(loop.sink_in_use()) << "the caller must keep the sink and leave the file open";
  sink.release();
  const auto t1 = Clock::now();
  while (loop.sink_in_use() && Clock::now() - t1 < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_FALSE(loop.sink_in_use());
  EXPECT_EQ(loop.points_stored(), 1u);
  loop.stop();
}

// The daemon's sink pairs the loop's records with the sweep's summaries by index: a point with no
// window (a refused setpoint), one whose window is given up before it was analysed (interrupted;
// an abort gives it up the same way) and the points around them each get their own summary and
// only their own window's samples; the given-up window's samples, complete later, go nowhere.
TEST(AcquisitionLoop, TheRunSinkPairsRecordsWithSummariesByIndexAroundWindowlessPoints) {
  auto rig = surrogate();
  acq::LoopOptions o;
  acq::AcquisitionLoop loop(rig->clock(), rig->angle(), rig->displacement(), o);
  loop.start();
  std::mutex m;
  std::vector<daemon::PointResult> written;
  daemon::RunPointSink sink([&](const daemon::PointResult& p) {
    std::lock_guard lock(m);
    written.push_back(p);
  });
  loop.begin_run(&sink, 1024, o.settle);
  auto summary = [](int index, daemon::PointStatus status) {
    daemon::PointSummary s;
    s.index = index;
    s.frequency_hz = 80.0 + 20.0 * index;
    s.status = status;
    return s;
  };
  const auto first = mini_sweep(*rig, loop, {80}, 0.2, 1.0);
  ASSERT_EQ(first.size(), 1u);
  sink.expect(summary(0, daemon::PointStatus::ok));
  loop.store_point(0, first[0]);
  sink.expect(summary(1, daemon::PointStatus::failed));  // its setpoint was refused: no window
  loop.store_point(1, std::nullopt, /*has_window=*/false);

  hal::Clock& clock = rig->clock();
  auto advance = [&](double to) {
    clock.wait_until(to);
    loop.set_horizon(clock.now_s());
    return clock.now_s();
  };
  double t = clock.now_s();
  loop.begin_point(2, 120.0, t);
  loop.open_window(2, t);
  t = advance(t + 0.5);
  loop.close_window(2, t);
  sink.expect(summary(2, daemon::PointStatus::discarded));
  loop.store_point(2, std::nullopt, /*has_window=*/false);  // given up before its analysis came

  loop.begin_point(3, 140.0, t);
  const double open3 = advance(t + 0.2);
  loop.open_window(3, open3);
  const double close3 = advance(open3 + 1.0);
  loop.close_window(3, close3);
  std::optional<acq::PointAnalysis> a3;
  for (int k = 0; k < 500 && !(a3 = loop.wait_point(3, std::chrono::milliseconds(20))); ++k) {
    advance(clock.now_s() + 0.05);
  }
  ASSERT_TRUE(a3);
  sink.expect(summary(3, daemon::PointStatus::ok));
  loop.store_point(3, a3);
  ASSERT_TRUE(loop.end_run(4, std::chrono::seconds(20))) << loop.storage_error();
  EXPECT_EQ(loop.storage_error(), "");
  EXPECT_EQ(sink.pending(), 0u);

  std::lock_guard lock(m);
  ASSERT_EQ(written.size(), 4u);
  std::sort(written.begin(), written.end(), [](const auto& x, const auto& y) { return x.summary.index < y.summary.index; });
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(written[static_cast<std::size_t>(i)].summary.frequency_hz, 80.0 + 20.0 * i);
  EXPECT_EQ(written[0].theta.size(), first[0].theta_count);
  EXPECT_EQ(written[0].dz.size(), first[0].dz_count);
  EXPECT_EQ(written[0].spectrum.power, first[0].spectrum.power);
  for (int i : {1, 2}) {
    EXPECT_TRUE(written[static_cast<std::size_t>(i)].theta.t.empty()) << "point " << i;
    EXPECT_TRUE(written[static_cast<std::size_t>(i)].dz.t.empty()) << "point " << i;
  }
  EXPECT_EQ(written[2].summary.status, daemon::PointStatus::discarded);
  const daemon::PointResult& p3 = written[3];
  EXPECT_EQ(p3.theta.size(), a3->theta_count);
  EXPECT_EQ(p3.dz.size(), a3->dz_count);
  ASSERT_FALSE(p3.theta.t.empty());
  for (double ts : p3.theta.t) {
    EXPECT_GT(ts, open3);
    EXPECT_LE(ts, close3);
  }
  loop.stop();
}

// live.omega says which phase of the point it comes from: "settling" (the stationarity test's
// omega) until the window opens, "acquiring" (the window's omega and error) inside it.
TEST(AcquisitionLoop, LiveOmegaFramesNameTheirPhase) {
  auto rig = surrogate();
  acq::LoopOptions o;
  std::mutex m;
  std::vector<daemon::json> frames;
  acq::AcquisitionLoop loop(rig->clock(), rig->angle(), rig->displacement(), o, [&](acq::LiveFrame&& f) {
    if (f.method != "live.omega") return;
    std::lock_guard lock(m);
    frames.push_back(std::move(f.params));
  });
  loop.start();
  RecordingSink sink;
  loop.begin_run(&sink, 1024, o.settle);
  ASSERT_EQ(mini_sweep(*rig, loop, {150}, 0.5, 1.0).size(), 1u);
  // The publisher thread may still hold the window's last frames: wait for them, bounded.
  const std::size_t want = 20;  // a 1 s window at live_interval_s = 0.05 s sends about 20
  for (const auto until = Clock::now() + std::chrono::seconds(5); Clock::now() < until;) {
    {
      std::lock_guard lock(m);
      if (std::count_if(frames.begin(), frames.end(), [](const auto& f) { return f.at("phase") == "acquiring"; }) >=
          static_cast<std::ptrdiff_t>(want / 2))
        break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  loop.stop();
  std::lock_guard lock(m);
  double last_settling = -1e300, first_acquiring = 1e300;
  std::size_t settling = 0, acquiring = 0;
  for (const auto& f : frames) {
    const std::string phase = f.at("phase");
    const double t = f.at("t_s");
    if (phase == "settling") {
      ++settling;
      last_settling = std::max(last_settling, t);
      EXPECT_TRUE(f.contains("stationary")) << f.dump();
    } else if (phase == "acquiring") {
      ++acquiring;
      first_acquiring = std::min(first_acquiring, t);
      EXPECT_TRUE(f.contains("stderr_rad_s")) << f.dump();
    } else {
      ADD_FAILURE() << "unexpected phase: " << f.dump();
    }
  }
  EXPECT_GT(settling, 0u);
  EXPECT_GT(acquiring, 0u);
  EXPECT_LT(last_settling, first_acquiring) << "settling frames come before the window's";
}

TEST(AcquisitionLoop, AStorageRingTooSmallForTheStallBackpressuresButNeverDrops) {
  // The policy's other side: when storage falls behind by more than its ring holds, the reader
  // waits (counted) and leaves the samples in the driver; nothing is dropped.
  auto rig = surrogate();
  acq::LoopOptions o;
  o.storage_ring_samples = 1024;
  acq::AcquisitionLoop loop(rig->clock(), rig->angle(), rig->displacement(), o);
  loop.start();
  RecordingSink sink(std::chrono::milliseconds(300));
  loop.begin_run(&sink, 1024, o.settle);
  const std::vector<double> f{80, 160, 240};
  const auto results = mini_sweep(*rig, loop, f, 0.2, 2.0);
  ASSERT_EQ(results.size(), f.size());
  for (const auto& r : results) loop.store_point(r.index, r);
  ASSERT_TRUE(loop.end_run(f.size(), std::chrono::seconds(20)));
  expect_no_drops(loop);
  EXPECT_GT(loop.counters(acq::StreamId::dz).backpressure_waits.load(), 0u);
  std::lock_guard lock(sink.m);
  ASSERT_EQ(sink.points.size(), f.size());
  for (const auto& p : sink.points) {
    EXPECT_NEAR(static_cast<double>(theta_of(p).size()), 400.0, 1.0);
    EXPECT_NEAR(static_cast<double>(dz_of(p).size()), 3000.0, 1.0);
  }
}

TEST(AcquisitionLoop, BetweenSweepsTheRingsAreDrainedSoARunningStreamFillsNothing) {
  TempDir dir("idle");
  auto rig = surrogate();
  daemon::RunStore store(dir.path);
  acq::LoopOptions o;
  o.storage_ring_samples = 4096;  // 2.7 s of the laser: a stalled idle consumer would fill it
  SweepEngine engine(*rig, store, "test", [](const std::string&, const daemon::json&) {}, o);
  ASSERT_TRUE(engine.start(plan_of({100}, 1.0, 0.5), {"t", "in-process"}));
  engine.join();
  // A wait during the sweep itself (a slow disk under a loaded machine) is legitimate backpressure,
  // not what this test pins: only the idle stream between sweeps must add none.
  const auto waits_after_sweep = engine.acquisition().counters_json()["dz"]["backpressure_waits"].get<std::uint64_t>();
  // The sensors stream on for 10 s (15000 laser samples, nearly 4 rings' worth), no sweep runs.
  // The rig's clock runs ahead of the wall here; in steps of 0.1 s (150 samples) every 30 ms the
  // ring holds 0.8 s of the consumers' wall time, 16 times their 50 ms idle poll, so only a
  // consumer that stalls (not one the loaded machine delays) fills it.
  for (int i = 0; i < 100; ++i) {
    rig->clock().wait_until(rig->clock().now_s() + 0.1);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  daemon::json c;
  for (int i = 0; i < 200; ++i) {
    c = engine.acquisition().counters_json();
    if (c["dz"]["storage_backlog"] == 0 && c["dz"]["analysis_backlog"] == 0 && c["theta"]["storage_backlog"] == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(c["dz"]["storage_backlog"], 0) << c.dump();
  EXPECT_EQ(c["dz"]["analysis_backlog"], 0) << c.dump();
  EXPECT_EQ(c["dz"]["backpressure_waits"].get<std::uint64_t>(), waits_after_sweep) << c.dump();
  // And the next sweep still cuts exact windows.
  ASSERT_TRUE(engine.start(plan_of({150}, 2.0, 0.5), {"t", "in-process"}));
  engine.join();
  const daemon::json st = engine.status();
  ASSERT_EQ(st["run"]["state"], "complete") << st.dump();
  EXPECT_NEAR(st["run"]["points"][0]["dz_samples"].get<double>(), 3000.0, 1.0);
}
