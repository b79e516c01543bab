#include <gtest/gtest.h>

#include "rheovane/daemon/live_hub.hpp"

using rheovane::daemon::json;
using rheovane::daemon::LiveHub;
using rheovane::daemon::acq::LiveFrame;

namespace {

struct Recorder {
  std::vector<std::pair<std::string, json>> sent;
  std::set<std::string> gone;
  LiveHub::Send send() {
    return [this](const std::string& peer, const json& n) {
      if (gone.count(peer)) return false;
      sent.emplace_back(peer, n);
      return true;
    };
  }
};

}  // namespace

TEST(LiveHub, DecimatesRollingFramesToTheAskedRateAndNumbersWhatItSends) {
  Recorder rec;
  double now = 0.0;
  LiveHub hub(rec.send(), [&] { return now; });
  hub.subscribe("a", {"omega", "point"}, 10.0);
  for (int i = 0; i < 100; ++i) {  // 100 omega frames over 1 s: 10 Hz keeps one in ten
    now = i * 0.01;
    hub.deliver({"live.omega", {{"i", i}}});
  }
  hub.deliver({"live.point", {{"p", 1}}});
  hub.deliver({"live.spectrum", {{"s", 1}}});  // not subscribed
  ASSERT_EQ(rec.sent.size(), 11u);
  for (std::size_t k = 0; k < rec.sent.size(); ++k) {
    EXPECT_EQ(rec.sent[k].second["params"]["seq"], k + 1) << "consecutive sequence numbers";
    EXPECT_EQ(rec.sent[k].second["jsonrpc"], "2.0");
  }
  EXPECT_EQ(rec.sent[1].second["params"]["decimated"], 9) << "the frame says how many were skipped";
  EXPECT_EQ(rec.sent.back().second["method"], "live.point");
}

TEST(LiveHub, RejectsUnknownStreamsAndRatesAndForgetsClosedSessions) {
  Recorder rec;
  LiveHub hub(rec.send());
  EXPECT_THROW(hub.subscribe("a", {"pressure"}, 10.0), std::invalid_argument);
  EXPECT_THROW(hub.subscribe("a", {}, 0.0), std::invalid_argument);
  EXPECT_THROW(hub.subscribe("a", {}, 5000.0), std::invalid_argument);
  hub.subscribe("a", {}, 10.0);
  hub.subscribe("b", {"sweep"}, 10.0);
  rec.gone.insert("a");
  hub.deliver({"live.sweep", {{"done", 1}}});
  EXPECT_EQ(hub.subscribers(), 1u);
  ASSERT_EQ(rec.sent.size(), 1u);
  EXPECT_EQ(rec.sent[0].first, "b");
  EXPECT_TRUE(hub.unsubscribe("b"));
  EXPECT_FALSE(hub.unsubscribe("b"));
}
