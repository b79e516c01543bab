// live.signals: theta and Delta Z reduced to bounded min/max bins per frame (live_signals.hpp),
// sent by the analysis consumer and passed by the hub without decimation.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "rheovane/daemon/acq_analysis.hpp"
#include "rheovane/daemon/live_hub.hpp"
#include "rheovane/daemon/live_signals.hpp"

using rheovane::daemon::json;
using rheovane::daemon::LiveHub;
using rheovane::daemon::acq::AnalysisBoard;
using rheovane::daemon::acq::AnalysisConsumer;
using rheovane::daemon::acq::LiveFrame;
using rheovane::daemon::acq::LiveSignals;
using rheovane::daemon::acq::LoopOptions;

namespace {

constexpr std::size_t theta = 0, dz = 1;

// Feeds both streams for `seconds` of sample time in stamp order (theta 200 Hz: a ramp at
// omega rad/s; Delta Z 1.5 kHz: a sine of `amp_m` at `f_hz`) and collects every frame.
std::vector<json> feed(LiveSignals& sig, double seconds, double omega, double amp_m, double f_hz) {
  std::vector<json> frames;
  const int nt = static_cast<int>(seconds * 200), nz = static_cast<int>(seconds * 1500);
  int it = 0, iz = 0;
  while (it < nt || iz < nz) {
    const double tt = it / 200.0, tz = iz / 1500.0;
    const bool take_theta = it < nt && (iz >= nz || tt <= tz);
    const bool due = take_theta ? sig.add(theta, tt, omega * tt, true)
                                : sig.add(dz, tz, amp_m * std::sin(2 * std::numbers::pi * f_hz * tz), true);
    (take_theta ? it : iz)++;
    if (due) frames.push_back(sig.take_frame());
  }
  return frames;
}

std::size_t total(const std::vector<json>& frames, const char* stream, const char* key) {
  std::size_t n = 0;
  for (const auto& f : frames) n += f.at(stream).at(key).get<std::size_t>();
  return n;
}

}  // namespace

TEST(LiveSignals, TenFramesASecondEachBoundedAndNothingLostBetweenThem) {
  LiveSignals sig;
  std::vector<json> frames = feed(sig, 3.0, 2.0, 1e-4, 200.0);
  frames.push_back(sig.take_frame());  // what the last frame had not sent yet (but the open bin)
  EXPECT_GE(frames.size(), 29u);
  EXPECT_LE(frames.size(), 32u);
  for (const auto& f : frames) {
    EXPECT_LE(f["theta"]["t_s"].size(), sig.max_bins_per_stream());
    EXPECT_LE(f["dz"]["t_s"].size(), 11u) << "10 ms bins, 100 ms frames";
    EXPECT_EQ(f["theta"]["unit"], "rad");
    EXPECT_EQ(f["dz"]["unit"], "mm");
  }
  // Every sample is in exactly one bin, except the last open bin's (2 theta, at most 15 Delta Z).
  EXPECT_GE(total(frames, "theta", "samples"), 600u - 2u);
  EXPECT_GE(total(frames, "dz", "samples"), 4500u - 15u);
  EXPECT_LE(total(frames, "dz", "samples"), 4500u);
  // Bins are in time order across frames, on the 10 ms grid, and theta's follow the ramp.
  double last_t = -1.0;
  for (const auto& f : frames) {
    for (std::size_t k = 0; k < f["theta"]["t_s"].size(); ++k) {
      const double t = f["theta"]["t_s"][k];
      EXPECT_GT(t, last_t);
      last_t = t;
      EXPECT_NEAR(std::fmod(t, 0.01), 0.005, 1e-9);
      EXPECT_NEAR(f["theta"]["max"][k].get<double>(), 2.0 * t, 2.0 * 0.01) << "theta is the ramp 2 rad/s * t";
      EXPECT_LE(f["theta"]["min"][k].get<double>(), f["theta"]["max"][k].get<double>());
    }
  }
}

TEST(LiveSignals, DeltaZBinsKeepTheDrivesEnvelopeWhereEveryNthSampleWouldAliasIt) {
  LiveSignals sig;
  // 0.1 mm at 110 Hz: every 15th sample of 1.5 kHz (100 Hz) would draw a 10 Hz wave of 0.1 mm
  // that the rig never made; each 10 ms bin spans a period, so its min and max are the envelope.
  std::vector<json> frames = feed(sig, 1.0, 0.0, 1e-4, 110.0);
  frames.push_back(sig.take_frame());
  std::size_t bins = 0;
  for (const auto& f : frames) {
    for (std::size_t k = 0; k < f["dz"]["t_s"].size(); ++k, ++bins) {
      EXPECT_NEAR(f["dz"]["max"][k].get<double>(), 0.1, 0.01) << "mm, at t = " << f["dz"]["t_s"][k];
      EXPECT_NEAR(f["dz"]["min"][k].get<double>(), -0.1, 0.01);
    }
  }
  EXPECT_GE(bins, 90u);
}

TEST(LiveSignals, InvalidSamplesAreCountedNotDrawn) {
  LiveSignals sig;
  for (int i = 0; i < 30; ++i) sig.add(dz, i / 1500.0, i % 3 == 0 ? std::nan("") : 1e-4, i % 5 != 0);
  sig.add(dz, 0.5, 1e-4, true);  // closes the open bins
  const json f = sig.take_frame();
  EXPECT_EQ(f["dz"]["samples"].get<std::size_t>() + f["dz"]["invalid"].get<std::size_t>(), 30u);
  EXPECT_GT(f["dz"]["invalid"].get<std::size_t>(), 10u);
  for (const auto& v : f["dz"]["max"]) EXPECT_DOUBLE_EQ(v.get<double>(), 0.1) << "no NaN, no flagged value";
}

TEST(LiveSignals, AClockThatStartsAgainStartsTheFramesAgain) {
  LiveSignals sig;
  feed(sig, 5.0, 1.0, 1e-4, 110.0);
  sig.take_frame();
  // The rig's clock starts again at 0 (a new timebase): frames come on the new grid at once,
  // and no bin mixes samples of the two.
  std::vector<json> frames = feed(sig, 1.0, 1.0, 1e-4, 110.0);
  frames.push_back(sig.take_frame());
  ASSERT_GE(frames.size(), 10u);
  for (const auto& f : frames) {
    for (const auto& t : f["dz"]["t_s"]) EXPECT_TRUE(t.get<double>() < 1.0 || t.get<double>() > 4.9) << t;
    EXPECT_LE(f["dz"]["t_s"].size(), 12u);
  }
  EXPECT_GE(total(frames, "dz", "samples"), 1500u - 30u) << "every sample of the new second is in a bin";
}

TEST(LiveSignals, AStreamFarBehindTheOtherStillSendsBoundedFrames) {
  LiveSignals sig;
  sig.add(theta, 100.0, 0.0, true);  // theta 100 s ahead: Delta Z's stamps never reach the frame's end
  std::vector<json> frames;
  for (int i = 0; i < 3000; ++i) {
    if (sig.add(dz, i / 1500.0, 1e-4, true)) frames.push_back(sig.take_frame());
  }
  ASSERT_GE(frames.size(), 4u) << "the bound on bins, not the clock, sent them";
  for (const auto& f : frames) EXPECT_LE(f["dz"]["t_s"].size(), sig.max_bins_per_stream());
}

TEST(LiveSignals, TheConsumerSendsThemAndTheHubPassesEveryOneToWhoAskedByName) {
  std::vector<LiveFrame> sent;
  AnalysisBoard board;
  AnalysisConsumer consumer(LoopOptions{}, board, [&](LiveFrame&& f) { sent.push_back(std::move(f)); });
  for (int i = 0; i < 200; ++i) consumer.take(theta, {i / 200.0, 0.5 * i / 200.0, true, 0});  // 1 s, idle rig
  std::vector<LiveFrame> signals;
  for (auto& f : sent) {
    if (f.method == "live.signals") signals.push_back(f);
  }
  ASSERT_GE(signals.size(), 9u);
  EXPECT_EQ(signals[0].params["phase"], "idle") << "between sweeps the signals still flow";
  EXPECT_EQ(signals[0].params["point"], -1);

  std::vector<std::pair<std::string, json>> out;
  double now = 0.0;
  LiveHub hub([&](const std::string& peer, const json& n) { out.emplace_back(peer, n); return true; },
              [&] { return now; });
  hub.subscribe("default", {}, 10.0);
  hub.subscribe("page", {"signals", "omega"}, 1.0);
  for (auto& f : signals) hub.deliver(std::move(f));  // all within one wall-clock instant
  ASSERT_EQ(out.size(), signals.size()) << "not decimated: each frame carries samples no other has";
  for (const auto& [peer, n] : out) {
    EXPECT_EQ(peer, "page") << "signals only when asked for by name";
    EXPECT_EQ(n["method"], "live.signals");
  }
  EXPECT_THROW(hub.subscribe("x", {"theta"}, 10.0), std::invalid_argument);
}
