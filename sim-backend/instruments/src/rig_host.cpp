#include "rheovane/sim/instruments/rig_host.hpp"

#include <array>
#include <cmath>

namespace rheovane::sim::instruments {

namespace {
constexpr double history_s = 2.0;  // enough for any streamer to look back one buffer
}

RigHost::RigHost(std::unique_ptr<hal::Rig> rig, double pump_period_s)
    : rig_(std::move(rig)),
      period_s_(pump_period_s),
      displacement_rate_hz_(rig_->displacement().nominal_rate_hz()),
      origin_(std::chrono::steady_clock::now()) {}

RigHost::~RigHost() { stop(); }

std::string RigHost::description() const {
  std::lock_guard lock(rig_mutex_);
  return rig_->description();
}

void RigHost::start() {
  if (running_.exchange(true)) return;
  origin_ = std::chrono::steady_clock::now();
  thread_ = std::thread([this] { pump(); });
}

void RigHost::stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

double RigHost::now_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - origin_).count();
}

void RigHost::pump() {
  std::array<hal::Sample, 256> buf{};
  double sim_offset = 0.0;
  bool have_offset = false;
  auto next = std::chrono::steady_clock::now();
  while (running_) {
    double t = now_s();
    std::vector<TimedValue> angles, heights;
    {
      std::lock_guard lock(rig_mutex_);
      hal::Clock& clock = rig_->clock();
      if (!have_offset) {
        // The rig's clock may not start at 0; host time t maps to rig time t + offset.
        sim_offset = clock.now_s();
        have_offset = true;
      }
      if (clock.is_simulated()) clock.wait_until(t + sim_offset);
      for (auto* stream : {static_cast<hal::SampleStream*>(&rig_->angle()),
                           static_cast<hal::SampleStream*>(&rig_->displacement())}) {
        auto& out = stream == &rig_->angle() ? angles : heights;
        for (int guard = 0; guard < 64; ++guard) {
          hal::ReadResult r = stream->read(buf);
          for (std::uint32_t i = 0; i < r.count; ++i)
            out.push_back({buf[i].t_s - sim_offset, buf[i].value, buf[i].valid && std::isfinite(buf[i].value)});
          if (!r.more) break;
        }
      }
    }
    {
      std::lock_guard lock(history_mutex_);
      for (auto& a : angles) angle_.push_back(a);
      for (auto& h : heights) displacement_.push_back(h);
      pumped_to_s_ = t;
      for (auto* h : {&angle_, &displacement_}) {
        while (h->size() > 2 && h->front().t_s < t - history_s) h->pop_front();
      }
    }
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(period_s_));
    auto now = std::chrono::steady_clock::now();
    if (next < now) next = now;  // a slow model: do not try to catch up in a burst
    std::this_thread::sleep_until(next);
  }
}

std::optional<TimedValue> RigHost::lookup(const std::deque<TimedValue>& h, double t_s, Pick pick) {
  if (h.empty()) return std::nullopt;
  if (t_s >= h.back().t_s) return h.back();
  if (t_s <= h.front().t_s) return h.front();
  std::size_t lo = 0, hi = h.size() - 1;
  while (hi - lo > 1) {
    std::size_t mid = (lo + hi) / 2;
    (h[mid].t_s <= t_s ? lo : hi) = mid;
  }
  const auto& a = h[lo];
  const auto& b = h[hi];
  if (pick == Pick::nearest) {
    const TimedValue& n = t_s - a.t_s <= b.t_s - t_s ? a : b;
    return TimedValue{t_s, n.value, n.valid};
  }
  if (!a.valid || !b.valid) return TimedValue{t_s, a.value, false};
  double w = b.t_s > a.t_s ? (t_s - a.t_s) / (b.t_s - a.t_s) : 0.0;
  return TimedValue{t_s, a.value + w * (b.value - a.value), true};
}

std::optional<TimedValue> RigHost::angle_at(double t_s) const {
  std::lock_guard lock(history_mutex_);
  return lookup(angle_, t_s);
}

std::optional<TimedValue> RigHost::displacement_at(double t_s, Pick pick) const {
  std::lock_guard lock(history_mutex_);
  return lookup(displacement_, t_s, pick);
}

double RigHost::displacement_rate_hz() const { return displacement_rate_hz_; }

bool RigHost::displacement_silent(double gap_s) const {
  std::lock_guard lock(history_mutex_);
  return !displacement_.empty() && pumped_to_s_ - displacement_.back().t_s > gap_s;
}

}  // namespace rheovane::sim::instruments
