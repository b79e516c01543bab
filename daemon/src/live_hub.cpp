#include "rheovane/daemon/live_hub.hpp"

#include <chrono>
#include <stdexcept>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {
namespace {

std::string stream_of(const std::string& method) {
  const std::string prefix = "live.";
  return method.rfind(prefix, 0) == 0 ? method.substr(prefix.size()) : method;
}

// Rolling omega and spectra: the newest frame says all the older ones did. Not signals: each of
// its frames carries samples no other frame has, so dropping one would cut a hole in theta(t);
// the analysis thread already bounds it (about 10 frames/s, 10 bins per stream each).
bool decimated_stream(const std::string& s) { return s == "omega" || s == "spectrum"; }

}  // namespace

const std::vector<std::string>& LiveHub::known_streams() {
  static const std::vector<std::string> s{"omega", "spectrum", "point", "sweep", "signals"};
  return s;
}

// signals (theta and Delta Z samples, the largest stream) only when asked for by name: clients
// written before it existed, and the CLI's watch, do not pay for it.
const std::vector<std::string>& LiveHub::default_streams() {
  static const std::vector<std::string> s{"omega", "spectrum", "point", "sweep"};
  return s;
}

LiveHub::LiveHub(Send send, WallClock wall_clock) : send_(std::move(send)), wall_(std::move(wall_clock)) {
  if (!wall_) {
    wall_ = [origin = std::chrono::steady_clock::now()] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - origin).count();
    };
  }
}

json LiveHub::subscribe(const std::string& peer, const std::vector<std::string>& streams, double rate_hz) {
  if (!(rate_hz > 0.0 && rate_hz <= 1000.0)) {
    throw std::invalid_argument("rate_hz must be in (0, 1000] Hz, got " + std::to_string(rate_hz));
  }
  Subscription sub;
  sub.rate_hz = rate_hz;
  for (const auto& s : streams.empty() ? default_streams() : streams) {
    bool known = false;
    for (const auto& k : known_streams()) known |= k == s;
    if (!known) throw std::invalid_argument("unknown stream '" + s + "': expected omega, spectrum, point, sweep or signals");
    sub.streams.insert(s);
  }
  std::lock_guard lock(mutex_);
  subs_[peer] = sub;
  return {{"streams", json(std::vector<std::string>(sub.streams.begin(), sub.streams.end()))}, {"rate_hz", rate_hz}};
}

bool LiveHub::unsubscribe(const std::string& peer) {
  std::lock_guard lock(mutex_);
  return subs_.erase(peer) > 0;
}

void LiveHub::deliver(acq::LiveFrame&& frame) {
  const std::string stream = stream_of(frame.method);
  const double now = wall_();
  std::lock_guard lock(mutex_);
  ++frames_in_;
  for (auto it = subs_.begin(); it != subs_.end();) {
    Subscription& sub = it->second;
    if (!sub.streams.count(stream)) {
      ++it;
      continue;
    }
    if (decimated_stream(stream)) {
      auto last = sub.last_sent.find(stream);
      if (last != sub.last_sent.end() && now - last->second < 1.0 / sub.rate_hz) {
        ++sub.decimated[stream];
        ++sub.skipped;
        ++it;
        continue;
      }
      sub.last_sent[stream] = now;
    }
    json params = frame.params;
    params["seq"] = ++sub.seq;
    params["decimated"] = sub.decimated[stream];
    sub.decimated[stream] = 0;
    ++sub.sent;
    if (!send_(it->first, jsonrpc::make_notification(frame.method, std::move(params)))) {
      it = subs_.erase(it);  // the session closed: the subscription goes with it
      continue;
    }
    ++it;
  }
}

json LiveHub::status() const {
  std::lock_guard lock(mutex_);
  json subs = json::array();
  for (const auto& [peer, s] : subs_) {
    subs.push_back({{"peer", peer},
                    {"streams", json(std::vector<std::string>(s.streams.begin(), s.streams.end()))},
                    {"rate_hz", s.rate_hz},
                    {"sent", s.sent},
                    {"decimated", s.skipped}});
  }
  return {{"subscriptions", subs}, {"frames", frames_in_}};
}

std::size_t LiveHub::subscribers() const {
  std::lock_guard lock(mutex_);
  return subs_.size();
}

}  // namespace rheovane::daemon
