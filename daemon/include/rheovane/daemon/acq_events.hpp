#pragma once
// The phase events the sweep posts to the acquisition loop's consumers (a point begins, its
// window opens, its window closes), the queue that carries them, and the walk that merges them
// with one stream's samples in stamp order. Storage and analysis each walk both streams with
// their own cursor, so they cut exactly the same windows whatever their lag.
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <vector>

#include "rheovane/daemon/acq_ring.hpp"
#include "rheovane/hal/sample.hpp"

namespace rheovane::daemon::acq {

inline constexpr std::size_t stream_count = 2;

struct PhaseEvent {
  enum class Kind : std::uint8_t { point, open, close };
  Kind kind = Kind::point;
  std::uint32_t run = 0;  // which run (begin_run counts them): point indices restart each run
  int index = 0;
  double t = 0.0;     // takes effect for samples stamped after t
  double f_hz = 0.0;  // the point's drive frequency (point events)
};

// Sweep thread -> one consumer. A few events per point, posted off the acquisition path: a
// short lock, and the queue never refuses one (nothing is ever dropped).
class EventQueue {
 public:
  void post(const PhaseEvent& e) {
    std::lock_guard lock(mutex_);
    pending_.push_back(e);
  }
  // Moves every posted event to the back of `out`.
  void take_all(std::vector<PhaseEvent>& out) {
    std::lock_guard lock(mutex_);
    out.insert(out.end(), pending_.begin(), pending_.end());
    pending_.clear();
  }

 private:
  std::mutex mutex_;
  std::vector<PhaseEvent> pending_;
};

// A consumer's copy of the events and, per stream, the next one that stream has not passed:
// the two streams advance independently.
class EventCursor {
 public:
  void pull(EventQueue& queue) { queue.take_all(events_); }
  [[nodiscard]] const PhaseEvent* next(std::size_t s) const {
    return cursor_[s] < events_.size() ? &events_[cursor_[s]] : nullptr;
  }
  void advance(std::size_t s) {
    passed_t_[s] = events_[cursor_[s]].t;
    ++cursor_[s];
  }
  // Stamp of the newest event stream s has passed; empty before the first.
  [[nodiscard]] std::optional<double> passed_t(std::size_t s) const { return passed_t_[s]; }
  // Forgets events every stream has passed (consumer thread: allocation is fine here).
  void trim() {
    const std::size_t done = *std::min_element(cursor_.begin(), cursor_.end());
    if (done < 64) return;
    events_.erase(events_.begin(), events_.begin() + static_cast<std::ptrdiff_t>(done));
    for (auto& c : cursor_) c -= done;
  }

 private:
  std::vector<PhaseEvent> events_;
  std::array<std::size_t, stream_count> cursor_{};
  std::array<std::optional<double>, stream_count> passed_t_{};
};

// One stream as a consumer sees it: its ring, the reader's drained mark, and the counter of
// samples that arrived after their window had closed.
struct StreamFeed {
  std::size_t index = 0;
  SpscRing<hal::Sample>* ring = nullptr;
  const std::atomic<double>* drained_s = nullptr;  // every sample stamped <= it is in the ring
  std::atomic<std::uint64_t>* late = nullptr;
};

struct WalkResult {
  bool moved = false;              // a sample was taken or an event passed
  std::optional<double> covered;   // the stream is complete up to here (empty: not known yet)
};

// Walks one stream for one consumer: takes the samples stamped <= horizon in order, passing the
// phase events that precede each; when no sample is left, passes the events that the reader's
// drained mark (less the delivery latency) shows to be behind. `handler` has pass(s, event) and
// take(s, sample).
template <class Handler>
WalkResult walk_stream(const StreamFeed& feed, EventCursor& events, double horizon, double latency_s, Handler& handler,
                       std::size_t max_samples) {
  const std::size_t s = feed.index;
  WalkResult r;
  for (std::size_t n = 0; n < max_samples; ++n) {
    // Read before the ring: a sample pushed after this load is stamped after the mark.
    const double drained = feed.drained_s->load(std::memory_order_acquire) - latency_s;
    hal::Sample* f = feed.ring->front();
    if (f && f->t_s <= horizon) {
      for (const PhaseEvent* e = events.next(s); e && e->t < f->t_s; e = events.next(s)) {
        handler.pass(s, *e);
        events.advance(s);
      }
      // Older than an event already passed: its window may already be closed.
      if (const auto p = events.passed_t(s); p && f->t_s <= *p) feed.late->fetch_add(1, std::memory_order_relaxed);
      handler.take(s, *f);
      r.covered = f->t_s;
      feed.ring->pop_front();
      r.moved = true;
      continue;
    }
    const double bound = f ? f->t_s : std::min(drained, horizon);
    for (const PhaseEvent* e = events.next(s); e && (f ? e->t < bound : e->t <= bound); e = events.next(s)) {
      handler.pass(s, *e);
      events.advance(s);
      r.moved = true;
    }
    if (!f && std::isfinite(bound)) r.covered = r.covered ? std::max(*r.covered, bound) : bound;
    break;
  }
  return r;
}

}  // namespace rheovane::daemon::acq
