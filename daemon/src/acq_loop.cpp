#include "rheovane/daemon/acq_loop.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "rheovane/daemon/acq_analysis.hpp"
#include "rheovane/daemon/acq_storage.hpp"

namespace rheovane::daemon::acq {
namespace {

constexpr double minus_infinity = -std::numeric_limits<double>::infinity();
constexpr auto rt_report_wait = std::chrono::seconds(5);
constexpr auto sweep_frames_wait = std::chrono::milliseconds(200);
// Samples a consumer takes from one stream per turn before it looks at the other.
constexpr std::size_t storage_turn_samples = 65536, analysis_turn_samples = 16384;

}  // namespace

AcquisitionLoop::AcquisitionLoop(hal::Clock& clock, hal::SampleStream& theta, hal::SampleStream& dz,
                                 LoopOptions options, LivePublish publish)
    : clock_(clock), streams_{&theta, &dz}, options_(std::move(options)), publish_(std::move(publish)),
      horizon_s_(minus_infinity), live_ring_(options_.live_ring_frames),
      analysis_board_(std::make_unique<AnalysisBoard>()), storage_board_(std::make_unique<StorageBoard>()) {
  for (std::size_t s = 0; s < stream_count; ++s) {
    storage_rings_[s] = std::make_unique<SpscRing<hal::Sample>>(options_.storage_ring_samples);
    analysis_rings_[s] = std::make_unique<SpscRing<hal::Sample>>(options_.analysis_ring_samples);
    drained_s_[s].store(minus_infinity);
  }
  analysis_board_->configure(options_.psd_nperseg, options_.settle);
}

AcquisitionLoop::~AcquisitionLoop() { stop(); }

void AcquisitionLoop::start() {
  if (running_.exchange(true)) return;
  rt_report_.memory = lock_process_memory(options_.rt.lock_memory);
  // The readers are the acquisition path proper; they alone get the RT scheduling. The report
  // is the first reader's (both ask for the same). It lives in members, not in this frame: a
  // reader slow to start must not find it gone.
  for (std::size_t s = 0; s < stream_count; ++s) {
    threads_.emplace_back([this, s] {
      auto [sched, affinity] = apply_thread_rt(options_.rt);
      if (s == 0) {
        std::lock_guard lock(rt_mutex_);
        rt_report_.sched = sched;
        rt_report_.affinity = affinity;
        rt_reported_ = true;
        rt_cv_.notify_all();
      }
      reader_main(s);
    });
  }
  {
    std::unique_lock lock(rt_mutex_);
    if (!rt_cv_.wait_for(lock, rt_report_wait, [&] { return rt_reported_; })) rt_report_.sched = "not reported yet";
    spdlog::info("acquisition loop: {} reader threads; RT {}", stream_count, rt_report_.line());
  }
  threads_.emplace_back([this] { storage_main(); });
  threads_.emplace_back([this] { analysis_main(); });
  threads_.emplace_back([this] { publisher_main(); });
}

void AcquisitionLoop::stop() {
  if (!running_.exchange(false)) return;
  storage_board_->wake();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

void AcquisitionLoop::idle_wait(int& empties) const {
  const auto cap = idle_.load(std::memory_order_relaxed) ? options_.idle_poll_max : options_.busy_poll_max;
  const auto sleep = std::min<std::chrono::microseconds>(cap, options_.idle_poll * (1LL << std::min(empties, 16)));
  std::this_thread::sleep_for(std::max(sleep, options_.idle_poll));
  if (empties < 16) ++empties;
}

// ---------------------------------------------------------------- readers (acquisition path)

bool AcquisitionLoop::push_lossless(SpscRing<hal::Sample>& ring, std::span<const hal::Sample> batch,
                                    StreamCounters& c) {
  std::size_t done = ring.push(batch);
  if (done == batch.size()) return true;
  // Full: the consumer is behind. Storage and analysis never drop, so wait here; the driver's
  // own buffer holds what arrives meanwhile. Counted, so a slow consumer is visible.
  c.backpressure_waits.fetch_add(1, std::memory_order_relaxed);
  while (done < batch.size()) {
    if (!running_.load(std::memory_order_relaxed)) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
    done += ring.push(batch.subspan(done));
  }
  return true;
}

// Counts a batch before it is pushed; the newest stamps go first so that a reader of the
// monitor that sees the counts also sees them.
void AcquisitionLoop::count_batch(std::span<const hal::Sample> batch, const hal::ReadResult& r, StreamCounters& c,
                                  double& last_t) {
  std::uint64_t invalid = 0, disorder = 0, lost = 0;
  std::optional<double> newest, newest_valid;
  for (const hal::Sample& x : batch) {
    invalid += x.valid ? 0 : 1;
    disorder += x.t_s < last_t ? 1 : 0;
    lost += x.lost_before;
    last_t = std::max(last_t, x.t_s);
    newest = std::max(newest.value_or(x.t_s), x.t_s);
    if (x.valid) newest_valid = std::max(newest_valid.value_or(x.t_s), x.t_s);
  }
  if (newest) c.newest_s.store(*newest, std::memory_order_release);
  if (newest_valid) c.newest_valid_s.store(*newest_valid, std::memory_order_release);
  if (r.status_code != static_cast<std::uint8_t>(hal::Status::ok)) c.read_errors.fetch_add(1, std::memory_order_relaxed);
  c.invalid.fetch_add(invalid, std::memory_order_release);
  c.out_of_order.fetch_add(disorder, std::memory_order_relaxed);
  c.lost.fetch_add(lost, std::memory_order_relaxed);
  c.read.fetch_add(batch.size(), std::memory_order_release);
}

void AcquisitionLoop::reader_main(std::size_t s) {
  hal::SampleStream& stream = *streams_[s];
  StreamCounters& c = counters_[s];
  std::vector<hal::Sample> buffer(options_.read_batch);  // allocated once, before the loop
  double last_t = minus_infinity;
  int empties = 0;
  while (running_.load(std::memory_order_relaxed)) {
    // Every sample stamped up to `before` is in the driver by now: once this read (and those
    // it needs) come back drained, the consumers may treat the stream as complete up to it.
    const double before = clock_.now_s();
    bool more = true;
    std::uint64_t got = 0;
    while (more && running_.load(std::memory_order_relaxed)) {
      const hal::ReadResult r = stream.read(buffer);
      more = r.more;
      const std::span<const hal::Sample> batch(buffer.data(), r.count);
      if (r.count == 0) {
        if (r.status_code != static_cast<std::uint8_t>(hal::Status::ok)) c.read_errors.fetch_add(1, std::memory_order_relaxed);
        break;
      }
      if (!push_lossless(*storage_rings_[s], batch, c)) return;
      if (!push_lossless(*analysis_rings_[s], batch, c)) return;
      count_batch(batch, r, c, last_t);
      got += r.count;
    }
    drained_s_[s].store(before, std::memory_order_release);
    if (got == 0) {
      idle_wait(empties);  // nothing arrived: wait for the device instead of spinning on it
    } else {
      empties = 0;
    }
  }
}

// ---------------------------------------------------------------- sweep-thread side

void AcquisitionLoop::post(const PhaseEvent& e) {
  storage_events_.post(e);
  analysis_events_.post(e);
}

void AcquisitionLoop::begin_run(PointSink* sink, std::size_t psd_nperseg, const SettleOptions& settle) {
  ++run_;
  storage_board_->begin_run(sink);
  analysis_board_->configure(psd_nperseg, settle);
}

void AcquisitionLoop::begin_point(int index, double f_hz, double t_s) {
  post({PhaseEvent::Kind::point, run_, index, t_s, f_hz});
}
void AcquisitionLoop::open_window(int index, double t_s) { post({PhaseEvent::Kind::open, run_, index, t_s, 0.0}); }
void AcquisitionLoop::close_window(int index, double t_s) { post({PhaseEvent::Kind::close, run_, index, t_s, 0.0}); }

void AcquisitionLoop::set_horizon(double t_s) {
  double cur = horizon_s_.load(std::memory_order_relaxed);
  while (t_s > cur && !horizon_s_.compare_exchange_weak(cur, t_s, std::memory_order_release)) {
  }
}

void AcquisitionLoop::set_idle(bool idle) {
  if (idle) {
    const auto until = std::chrono::steady_clock::now() + sweep_frames_wait;
    while (sweep_frames_published_.load() < sweep_frames_pushed_.load() && running_.load() &&
           std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  idle_.store(idle, std::memory_order_relaxed);
  horizon_s_.store(idle ? std::numeric_limits<double>::infinity() : clock_.now_s(), std::memory_order_release);
}

std::optional<PointAnalysis> AcquisitionLoop::wait_point(int index, std::chrono::milliseconds timeout) {
  return analysis_board_->wait_point(index, timeout);
}

LiveState AcquisitionLoop::wait_live(double t_s, std::chrono::milliseconds timeout) {
  return analysis_board_->wait_live(t_s, timeout);
}

void AcquisitionLoop::store_point(int index, std::optional<PointAnalysis> analysis, bool has_window) {
  storage_board_->submit(index, std::move(analysis), has_window);
}

bool AcquisitionLoop::end_run(std::size_t points, std::chrono::milliseconds timeout) {
  return storage_board_->end_run(points, timeout, running_);
}

bool AcquisitionLoop::sink_in_use() const { return storage_board_->sink_in_use(); }
std::string AcquisitionLoop::storage_error() const { return storage_board_->error(); }
std::uint64_t AcquisitionLoop::points_stored() const { return storage_board_->stored(); }

RtReport AcquisitionLoop::rt_report() const {
  std::lock_guard lock(rt_mutex_);
  return rt_report_;
}

void AcquisitionLoop::publish_sweep_frame(LiveFrame&& frame) {
  std::lock_guard lock(sweep_frame_mutex_);  // one producer at a time for this ring
  if (sweep_frame_ring_.push_one(std::move(frame))) {
    sweep_frames_pushed_.fetch_add(1);
  } else {
    live_dropped_.fetch_add(1, std::memory_order_relaxed);
  }
}

void AcquisitionLoop::set_publisher(LivePublish publish) {
  std::lock_guard lock(publish_mutex_);
  publish_ = std::move(publish);
}

LiveMonitor AcquisitionLoop::monitor() const {
  LiveMonitor m;
  m.updated_at_s = clock_.now_s();
  for (std::size_t s = 0; s < stream_count; ++s) {
    const StreamCounters& c = counters_[s];
    StreamMonitor& sm = m.streams[s];
    // The drain mark first: the reader stores it after the stamps of what it drained, so the
    // stamps read next are at least that new, and a silence is never overstated by a race.
    const double drained = drained_s_[s].load(std::memory_order_acquire);
    if (std::isfinite(drained)) sm.drained_to_s = drained;
    sm.taken = c.read.load(std::memory_order_acquire);
    sm.invalid = c.invalid.load(std::memory_order_acquire);
    sm.lost = c.lost.load(std::memory_order_relaxed);
    sm.read_errors = c.read_errors.load(std::memory_order_relaxed);
    if (sm.taken > 0) sm.newest_sample_s = c.newest_s.load(std::memory_order_acquire);
    if (sm.taken > sm.invalid) sm.newest_valid_s = c.newest_valid_s.load(std::memory_order_acquire);
  }
  const DriveEstimate d = analysis_board_->drive();
  m.drive_frequency_hz = d.frequency_hz;
  m.drive_amplitude_m = d.amplitude_m;
  m.plate_acceleration_m_s2 = d.acceleration_m_s2;
  m.omega_rad_s = d.omega_rad_s;
  m.estimates_at_s = d.at_s;
  return m;
}

json AcquisitionLoop::counters_json() const {
  json j = json::object();
  for (std::size_t s = 0; s < stream_count; ++s) {
    const StreamCounters& c = counters_[s];
    j[stream_names[s]] = {{"read", c.read.load()},
                          {"invalid", c.invalid.load()},
                          {"lost", c.lost.load()},
                          {"out_of_order", c.out_of_order.load()},
                          {"backpressure_waits", c.backpressure_waits.load()},
                          {"late", c.late.load()},
                          {"read_errors", c.read_errors.load()},
                          {"storage_backlog", storage_rings_[s]->size()},
                          {"analysis_backlog", analysis_rings_[s]->size()}};
  }
  j["live_dropped"] = live_dropped_.load();
  j["rt"] = rt_report().line();
  return j;
}

// ---------------------------------------------------------------- consumers

StreamFeed AcquisitionLoop::feed(std::size_t s, bool to_storage) {
  return {s, (to_storage ? storage_rings_ : analysis_rings_)[s].get(), &drained_s_[s], &counters_[s].late};
}

void AcquisitionLoop::storage_main() {
  std::array<double, stream_count> rates{};
  for (std::size_t s = 0; s < stream_count; ++s) rates[s] = streams_[s]->nominal_rate_hz();
  StorageConsumer consumer(rates, options_.storage_probe);
  EventCursor events;
  const std::array<StreamFeed, stream_count> feeds{feed(0, true), feed(1, true)};
  int empties = 0;
  while (running_.load(std::memory_order_relaxed)) {
    const double h = horizon_s_.load(std::memory_order_acquire);
    events.pull(storage_events_);
    bool moved = false;
    consumer.begin_turn();
    for (std::size_t s = 0; s < stream_count; ++s) {
      moved |= walk_stream(feeds[s], events, h, options_.delivery_latency_s, consumer, storage_turn_samples).moved;
      consumer.end_stream(s);
    }
    events.trim();
    // Join finished records with the points the sweep released (a point released without its
    // window goes alone) and hand them to the sink.
    moved |= storage_board_->write_ready(consumer.complete()) > 0;
    if (moved) {
      empties = 0;
    } else {
      idle_wait(empties);
    }
  }
}

void AcquisitionLoop::analysis_main() {
  AnalysisConsumer consumer(options_, *analysis_board_, [this](LiveFrame&& f) {
    if (!live_ring_.push_one(std::move(f))) live_dropped_.fetch_add(1, std::memory_order_relaxed);
  });
  EventCursor events;
  const std::array<StreamFeed, stream_count> feeds{feed(0, false), feed(1, false)};
  int empties = 0;
  while (running_.load(std::memory_order_relaxed)) {
    const double h = horizon_s_.load(std::memory_order_acquire);
    events.pull(analysis_events_);
    bool moved = false;
    std::optional<double> theta_covered;
    for (std::size_t s = 0; s < stream_count; ++s) {
      const WalkResult w = walk_stream(feeds[s], events, h, options_.delivery_latency_s, consumer, analysis_turn_samples);
      moved |= w.moved;
      if (s == static_cast<std::size_t>(StreamId::theta)) theta_covered = w.covered;
    }
    events.trim();
    consumer.post_state(moved, theta_covered);
    if (moved) {
      empties = 0;
    } else {
      idle_wait(empties);
    }
  }
}

void AcquisitionLoop::publisher_main() {
  LiveFrame f;
  int empties = 0;
  auto deliver = [&] {
    std::lock_guard lock(publish_mutex_);
    if (publish_) publish_(std::move(f));
  };
  while (running_.load(std::memory_order_relaxed)) {
    bool any = false;
    for (bool more = true; more;) {
      more = false;
      if (live_ring_.pop_one(f)) {
        deliver();
        more = any = true;
      }
      if (sweep_frame_ring_.pop_one(f)) {
        deliver();
        sweep_frames_published_.fetch_add(1);
        more = any = true;
      }
    }
    if (any) {
      empties = 0;
    } else {
      idle_wait(empties);
    }
  }
}

}  // namespace rheovane::daemon::acq
