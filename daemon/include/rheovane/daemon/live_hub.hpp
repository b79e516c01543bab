#pragma once
// Live subscriptions: which WebSocket client wants which live streams at what rate. The
// acquisition loop's publisher thread hands every live frame to deliver(); each subscriber
// gets the frames of its streams as JSON-RPC notifications numbered by a per-subscription
// sequence (consecutive, so a client sees a gap only where frames were decimated, and the
// notification says how many), rolling omega and spectra decimated to the rate it asked for
// (the newest frame wins), point, sweep and signals frames never decimated (signals: theta
// and Delta Z binned by the analysis thread, about 10 frames/s, each with samples no other has). Sending must not block:
// the RPC server queues per session and drops (and counts) when a client stops reading.
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "rheovane/daemon/acq_loop.hpp"

namespace rheovane::daemon {

class LiveHub {
 public:
  // Sends one notification to the WebSocket session `peer`; false when that session is gone.
  using Send = std::function<bool(const std::string& peer, const json& notification)>;
  using WallClock = std::function<double()>;  // seconds; injectable for tests

  static const std::vector<std::string>& known_streams();  // omega, spectrum, point, sweep, signals
  static const std::vector<std::string>& default_streams();  // all but signals (asked for by name)

  explicit LiveHub(Send send, WallClock wall_clock = {});

  // Replaces any earlier subscription of this peer. Throws std::invalid_argument naming an
  // unknown stream or a rate outside (0, 1000] Hz.
  json subscribe(const std::string& peer, const std::vector<std::string>& streams, double rate_hz);
  bool unsubscribe(const std::string& peer);
  void deliver(acq::LiveFrame&& frame);
  [[nodiscard]] json status() const;
  [[nodiscard]] std::size_t subscribers() const;

 private:
  struct Subscription {
    std::set<std::string> streams;
    double rate_hz = 10.0;
    std::uint64_t seq = 0;
    std::map<std::string, double> last_sent;         // stream -> wall time
    std::map<std::string, std::uint64_t> decimated;  // stream -> frames skipped since last sent
    std::uint64_t sent = 0, skipped = 0;
  };

  Send send_;
  WallClock wall_;
  mutable std::mutex mutex_;  // API threads vs. the publisher thread: not on the acquisition path
  std::map<std::string, Subscription> subs_;
  std::uint64_t frames_in_ = 0;
};

}  // namespace rheovane::daemon
