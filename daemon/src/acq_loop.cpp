#include "rheovane/daemon/acq_loop.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "rheovane/analysis/streaming.hpp"

namespace rheovane::daemon::acq {
namespace {

constexpr auto consumer_idle = std::chrono::microseconds(200);
// Idle threads back off to this many times their base poll (when no sweep runs, the loop
// should cost almost nothing); the first sample brings them back to the base period.
constexpr int max_backoff = 8;

void idle_sleep(std::chrono::microseconds base, int& empties) {
  std::this_thread::sleep_for(base * std::min(max_backoff, 1 << std::min(empties, 3)));
  if (empties < 16) ++empties;
}

// Welch is run at fs = 1 while the window streams in (its rate is only known exactly once the
// window's stamps are all in, as the batch takes it); densities scale as 1/fs, bins as fs.
analysis::Spectrum rescale(analysis::Spectrum s, double fs) {
  for (double& f : s.frequency_hz) f *= fs;
  for (double& p : s.power) p /= fs;
  return s;
}

json spectrum_json(const analysis::Spectrum& s) {
  return {{"frequency_hz", s.frequency_hz}, {"power_mm2_per_hz", s.power}, {"segments", s.segments}};
}

}  // namespace

// Each consumer keeps its own copy of the phase events and, per stream, the index of the next
// event that stream's samples have not yet passed: the two streams advance independently.
struct AcquisitionLoop::Consumer {
  std::vector<Event> events;
  std::array<std::size_t, stream_count> cursor{};
  std::array<double, stream_count> passed_t{-1e300, -1e300};

  void pull(SpscRing<Event>& ring) {
    Event e;
    while (ring.pop_one(e)) events.push_back(e);
  }
  // Forgets events every stream has passed (consumer thread: allocation is fine here).
  void trim() {
    std::size_t done = std::min(cursor[0], cursor[1]);
    if (done < 64) return;
    events.erase(events.begin(), events.begin() + static_cast<std::ptrdiff_t>(done));
    for (auto& c : cursor) c -= done;
  }
};

// The analysis thread's state for the current point: streaming omega and Welch over the
// window, the settling test before it, and the lock-in sums for the drive phase.
class AcquisitionLoop::Analysis {
 public:
  struct Stream {
    int point = -1;
    bool settling = false, in_window = false;
    double f_hz = 0.0, t0 = 0.0, t1 = 0.0;
    double t_first = 0.0, t_last = 0.0, next_live_t = 0.0;
    std::size_t count = 0, invalid = 0;
  };
  std::array<Stream, stream_count> st;
  StationarityTest settle;
  analysis::StreamingOmega omega;
  std::unique_ptr<analysis::StreamingWelch> welch;
  std::size_t welch_segments_sent = 0;
  std::size_t nperseg = 1024;
  double last_valid_mm = 0.0;
  bool have_valid = false;
  double lockin_c = 0.0, lockin_s = 0.0, lockin_n = 0.0;
  std::uint64_t stationary_published = 0;
};

AcquisitionLoop::AcquisitionLoop(hal::Clock& clock, hal::SampleStream& theta, hal::SampleStream& dz,
                                 LoopOptions options, LivePublish publish)
    : clock_(clock), streams_{&theta, &dz}, options_(std::move(options)), publish_(std::move(publish)),
      live_ring_(options_.live_ring_frames), analysis_(std::make_unique<Analysis>()) {
  for (std::size_t s = 0; s < stream_count; ++s) {
    storage_rings_[s] = std::make_unique<SpscRing<hal::Sample>>(options_.storage_ring_samples);
    analysis_rings_[s] = std::make_unique<SpscRing<hal::Sample>>(options_.analysis_ring_samples);
    drained_s_[s].store(-1e300);
  }
  psd_nperseg_ = options_.psd_nperseg;
  settle_ = options_.settle;
}

AcquisitionLoop::~AcquisitionLoop() { stop(); }

void AcquisitionLoop::start() {
  if (running_.exchange(true)) return;
  rt_report_.memory = lock_process_memory(options_.rt.lock_memory);
  // The readers are the acquisition path proper; they alone get the RT scheduling. The report
  // is the first reader's (both ask for the same), written before the log line.
  std::mutex m;
  std::condition_variable cv;
  bool reported = false;
  for (int s = 0; s < static_cast<int>(stream_count); ++s) {
    threads_.emplace_back([this, s, &m, &cv, &reported] {
      auto [sched, affinity] = apply_thread_rt(options_.rt);
      if (s == 0) {
        std::lock_guard lock(m);
        rt_report_.sched = sched;
        rt_report_.affinity = affinity;
        reported = true;
        cv.notify_all();
      }
      reader_main(s);
    });
  }
  {
    std::unique_lock lock(m);
    cv.wait_for(lock, std::chrono::seconds(5), [&] { return reported; });
  }
  spdlog::info("acquisition loop: {} reader threads; RT {}", stream_count, rt_report_.line());
  threads_.emplace_back([this] { storage_main(); });
  threads_.emplace_back([this] { analysis_main(); });
  threads_.emplace_back([this] { publisher_main(); });
}

void AcquisitionLoop::stop() {
  if (!running_.exchange(false)) return;
  store_cv_.notify_all();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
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

void AcquisitionLoop::reader_main(int s) {
  hal::SampleStream& stream = *streams_[static_cast<std::size_t>(s)];
  StreamCounters& c = counters_[static_cast<std::size_t>(s)];
  SpscRing<hal::Sample>& to_storage = *storage_rings_[static_cast<std::size_t>(s)];
  SpscRing<hal::Sample>& to_analysis = *analysis_rings_[static_cast<std::size_t>(s)];
  std::vector<hal::Sample> buffer(options_.read_batch);  // allocated once, before the loop
  double last_t = -1e300;
  int empties = 0;
  while (running_.load(std::memory_order_relaxed)) {
    // Every sample stamped up to `before` is in the driver by now: once this read (and those
    // it needs) come back drained, the consumers may treat the stream as complete up to it.
    const double before = clock_.now_s();
    bool more = true;
    std::uint64_t got = 0;
    while (more && running_.load(std::memory_order_relaxed)) {
      const hal::ReadResult r = stream.read(buffer);
      if (r.status_code != static_cast<std::uint8_t>(hal::Status::ok)) c.read_errors.fetch_add(1, std::memory_order_relaxed);
      more = r.more;
      if (r.count == 0) break;
      std::uint64_t invalid = 0, disorder = 0;
      for (std::uint32_t i = 0; i < r.count; ++i) {
        invalid += buffer[i].valid ? 0 : 1;
        disorder += buffer[i].t_s < last_t ? 1 : 0;
        last_t = std::max(last_t, buffer[i].t_s);
      }
      const std::span<const hal::Sample> batch(buffer.data(), r.count);
      if (!push_lossless(to_storage, batch, c)) return;
      if (!push_lossless(to_analysis, batch, c)) return;
      c.read.fetch_add(r.count, std::memory_order_relaxed);
      c.invalid.fetch_add(invalid, std::memory_order_relaxed);
      c.out_of_order.fetch_add(disorder, std::memory_order_relaxed);
      got += r.count;
    }
    drained_s_[static_cast<std::size_t>(s)].store(before, std::memory_order_release);
    if (got == 0) {
      idle_sleep(options_.idle_poll, empties);
    } else {
      empties = 0;
    }
  }
}

// ---------------------------------------------------------------- sweep-thread side

void AcquisitionLoop::post(const Event& e) {
  std::lock_guard lock(post_mutex_);
  // The rings hold 1024 events, far more than a consumer can lag by (a few per point); a full
  // ring means a consumer thread is gone, so waiting (bounded) is the honest choice.
  for (SpscRing<Event>* r : {&storage_events_, &analysis_events_}) {
    Event copy = e;
    for (int tries = 0; !r->push_one(std::move(copy)) && tries < 20000; ++tries) {
      std::this_thread::sleep_for(std::chrono::microseconds(100));
      copy = e;
    }
  }
}

void AcquisitionLoop::begin_run(PointSink* sink, std::size_t psd_nperseg, const SettleOptions& settle) {
  {
    std::lock_guard lock(store_mutex_);
    sink_ = sink;
    storage_error_.clear();
    summaries_.clear();
    points_stored_ = 0;
  }
  {
    std::lock_guard lock(result_mutex_);
    results_.clear();
    psd_nperseg_ = psd_nperseg;
    settle_ = settle;
  }
}

void AcquisitionLoop::begin_point(int index, double f_hz, double t_s) { post({Event::point, index, t_s, f_hz}); }
void AcquisitionLoop::open_window(int index, double t_s) { post({Event::open, index, t_s, 0.0}); }
void AcquisitionLoop::close_window(int index, double t_s) { post({Event::close, index, t_s, 0.0}); }

void AcquisitionLoop::set_horizon(double t_s) {
  double cur = horizon_s_.load(std::memory_order_relaxed);
  while (t_s > cur && !horizon_s_.compare_exchange_weak(cur, t_s, std::memory_order_release)) {
  }
}

void AcquisitionLoop::set_idle(bool idle) {
  horizon_s_.store(idle ? std::numeric_limits<double>::infinity() : clock_.now_s(), std::memory_order_release);
}

std::optional<PointAnalysis> AcquisitionLoop::wait_point(int index, std::chrono::milliseconds timeout) {
  std::unique_lock lock(result_mutex_);
  if (!result_cv_.wait_for(lock, timeout, [&] { return results_.count(index) > 0; })) return std::nullopt;
  PointAnalysis a = std::move(results_[index]);
  results_.erase(index);
  return a;
}

LiveState AcquisitionLoop::wait_live(double t_s, std::chrono::milliseconds timeout) {
  std::unique_lock lock(result_mutex_);
  result_cv_.wait_for(lock, timeout, [&] { return live_state_.theta_processed_s >= t_s; });
  return live_state_;
}

void AcquisitionLoop::store_point(const PointSummary& summary, const analysis::Spectrum& spectrum, bool has_window) {
  std::lock_guard lock(store_mutex_);
  summaries_[summary.index] = {summary, spectrum, has_window};
  store_cv_.notify_all();
}

bool AcquisitionLoop::end_run(std::size_t points, std::chrono::milliseconds timeout) {
  std::unique_lock lock(store_mutex_);
  const bool ok = store_cv_.wait_for(lock, timeout, [&] { return points_stored_.load() >= points || !running_; });
  sink_ = nullptr;
  summaries_.clear();
  // A write already under way still holds the sink: give it the same time again to return, so the
  // caller does not close the file under it (sink_in_use() tells when it did not).
  store_cv_.wait_for(lock, timeout, [&] { return !sink_busy_; });
  return ok && points_stored_.load() >= points;
}

bool AcquisitionLoop::sink_in_use() const {
  std::lock_guard lock(store_mutex_);
  return sink_busy_;
}

std::string AcquisitionLoop::storage_error() const {
  std::lock_guard lock(store_mutex_);
  return storage_error_;
}

void AcquisitionLoop::publish_sweep_frame(LiveFrame&& frame) {
  std::lock_guard lock(post_mutex_);  // one producer at a time for this ring
  if (!sweep_frame_ring_.push_one(std::move(frame))) live_dropped_.fetch_add(1, std::memory_order_relaxed);
}

void AcquisitionLoop::set_publisher(LivePublish publish) {
  std::lock_guard lock(publish_mutex_);
  publish_ = std::move(publish);
}

json AcquisitionLoop::counters_json() const {
  json j = json::object();
  for (std::size_t s = 0; s < stream_count; ++s) {
    const StreamCounters& c = counters_[s];
    j[stream_names[s]] = {{"read", c.read.load()},
                          {"invalid", c.invalid.load()},
                          {"out_of_order", c.out_of_order.load()},
                          {"backpressure_waits", c.backpressure_waits.load()},
                          {"storage_dropped", c.storage_dropped.load()},
                          {"analysis_dropped", c.analysis_dropped.load()},
                          {"late", c.late.load()},
                          {"read_errors", c.read_errors.load()},
                          {"storage_backlog", storage_rings_[s]->size()},
                          {"analysis_backlog", analysis_rings_[s]->size()}};
  }
  j["live_dropped"] = live_dropped_.load();
  j["rt"] = rt_report_.line();
  return j;
}

// ---------------------------------------------------------------- consumers

// Walks one stream of one consumer: takes the samples stamped <= horizon in order, passing the
// phase events that precede each; when no classifiable sample is left, passes the events that
// the next sample (or, with the ring empty, the reader's drained mark) shows to be behind it.
// Returns the time up to which this stream is now covered, or nullopt when nothing moved.
template <class Pass, class Take>
static std::optional<double> walk_stream(std::size_t s, SpscRing<hal::Sample>& ring, auto& cons, double h,
                                         const std::atomic<double>& drained_mark, double latency, StreamCounters& c,
                                         Pass&& pass, Take&& take, std::size_t max_samples) {
  bool moved = false;
  double covered = -1e300;
  for (std::size_t n = 0; n < max_samples; ++n) {
    const double drained = drained_mark.load(std::memory_order_acquire) - latency;  // before the ring
    hal::Sample* f = ring.front();
    if (f && f->t_s <= h) {
      while (cons.cursor[s] < cons.events.size() && cons.events[cons.cursor[s]].t < f->t_s) {
        pass(s, cons.events[cons.cursor[s]]);
        cons.passed_t[s] = cons.events[cons.cursor[s]].t;
        ++cons.cursor[s];
      }
      // Older than an event already passed: its window may already be closed.
      if (f->t_s <= cons.passed_t[s]) c.late.fetch_add(1, std::memory_order_relaxed);
      take(s, *f);
      covered = f->t_s;
      ring.pop_front();
      moved = true;
      continue;
    }
    const double bound = f ? f->t_s : std::min(drained, h);
    while (cons.cursor[s] < cons.events.size() &&
           (f ? cons.events[cons.cursor[s]].t < bound : cons.events[cons.cursor[s]].t <= bound)) {
      pass(s, cons.events[cons.cursor[s]]);
      cons.passed_t[s] = cons.events[cons.cursor[s]].t;
      ++cons.cursor[s];
      moved = true;
    }
    if (!f) covered = std::max(covered, bound);
    break;
  }
  if (!moved && covered <= -1e299) return std::nullopt;
  return covered;
}

void AcquisitionLoop::storage_main() {
  Consumer cons;
  struct Window {
    int point = -1;
    bool in_window = false;
  };
  std::array<Window, stream_count> win;
  std::map<int, std::array<analysis::Series, stream_count>> open_series;  // point -> records
  std::map<int, int> closed_streams;                                        // point -> streams closed
  std::map<int, std::array<analysis::Series, stream_count>> complete;       // awaiting summaries
  int empties = 0;
  std::array<std::size_t, stream_count> reserve{};
  for (std::size_t s = 0; s < stream_count; ++s) {
    reserve[s] = static_cast<std::size_t>(std::max(1.0, streams_[s]->nominal_rate_hz()) * 4.0);
  }

  auto pass = [&](std::size_t s, const Event& e) {
    switch (e.kind) {
      case Event::point:
        win[s] = {e.index, false};
        break;
      case Event::open: {
        win[s] = {e.index, true};
        analysis::Series& ser = open_series[e.index][s];
        ser.t.reserve(reserve[s]);
        ser.v.reserve(reserve[s]);
        ser.valid.reserve(reserve[s]);
        break;
      }
      case Event::close:
        win[s].in_window = false;
        open_series[e.index];  // a window closed at once still yields (empty) records
        if (++closed_streams[e.index] == static_cast<int>(stream_count)) {
          complete[e.index] = std::move(open_series[e.index]);
          open_series.erase(e.index);
          closed_streams.erase(e.index);
        }
        break;
    }
  };
  std::array<double, stream_count> newest{};
  auto take = [&](std::size_t s, const hal::Sample& x) {
    newest[s] = x.t_s;
    if (!win[s].in_window) return;
    analysis::Series& ser = open_series[win[s].point][s];
    ser.t.push_back(x.t_s);
    ser.v.push_back(x.value);
    ser.valid.push_back(x.valid ? 1 : 0);
  };

  while (running_.load(std::memory_order_relaxed)) {
    bool progress = false;
    const double h = horizon_s_.load(std::memory_order_acquire);
    cons.pull(storage_events_);
    for (std::size_t s = 0; s < stream_count; ++s) {
      newest[s] = -1e300;
      progress |= walk_stream(s, *storage_rings_[s], cons, h, drained_s_[s], options_.delivery_latency_s, counters_[s],
                              pass, take, 65536)
                      .has_value();
      if (newest[s] > -1e299 && options_.storage_probe) options_.storage_probe(s, newest[s]);
    }
    cons.trim();

    // Pair finished records with the sweep's summaries (or write a summary with no window
    // alone) and hand them to the sink, outside the lock.
    std::unique_lock lock(store_mutex_);
    for (auto it = summaries_.begin(); it != summaries_.end();) {
      auto rec = complete.find(it->first);
      const bool bare = !it->second.has_window;
      if (!bare && rec == complete.end()) {
        ++it;
        continue;
      }
      PointResult pr;
      pr.summary = it->second.summary;
      pr.spectrum = std::move(it->second.spectrum);
      if (!bare) {
        pr.theta = std::move(rec->second[0]);
        pr.dz = std::move(rec->second[1]);
        complete.erase(rec);
      }
      it = summaries_.erase(it);
      PointSink* sink = sink_;
      sink_busy_ = sink != nullptr;  // end_run waits for this before the sink may go
      lock.unlock();
      std::string error;
      try {
        if (sink) sink->write_point(pr);
      } catch (const std::exception& e) {
        error = e.what();
      }
      lock.lock();
      sink_busy_ = false;
      if (!error.empty()) storage_error_ = error;
      points_stored_.fetch_add(1);
      store_cv_.notify_all();
      progress = true;
      it = summaries_.begin();  // the map may have changed while unlocked
    }
    lock.unlock();
    if (!progress) {
      idle_sleep(consumer_idle, empties);
    } else {
      empties = 0;
    }
  }
}

void AcquisitionLoop::analysis_main() {
  Consumer cons;
  int empties = 0;
  Analysis& a = *analysis_;
  SettleOptions settle;
  std::size_t nperseg = 1024;
  {
    std::lock_guard lock(result_mutex_);  // begin_run may be writing them
    settle = settle_;
    nperseg = psd_nperseg_;
  }
  const auto theta = static_cast<std::size_t>(StreamId::theta), dz = static_cast<std::size_t>(StreamId::dz);

  auto push_live = [&](LiveFrame&& f) {
    if (!live_ring_.push_one(std::move(f))) live_dropped_.fetch_add(1, std::memory_order_relaxed);
  };
  auto omega_frame = [&](double t, bool acquiring) {
    json p = {{"point", a.st[theta].point}, {"f_hz", a.st[theta].f_hz}, {"t_s", t},
              {"phase", acquiring ? "acquiring" : "settling"}};
    if (acquiring) {
      const analysis::OmegaEstimate w = a.omega.estimate();
      p["omega_rad_s"] = w.ok ? json(w.omega_rad_s) : json(nullptr);
      p["stderr_rad_s"] = w.ok ? json(w.stderr_rad_s) : json(nullptr);
      p["stderr_converged"] = w.stderr_converged;
      p["samples"] = w.samples_used;
    } else {
      p["omega_rad_s"] = a.settle.blocks_done() > 0 ? json(a.settle.last_omega()) : json(nullptr);
      p["stationary"] = a.settle.stationary();
    }
    push_live({"live.omega", std::move(p)});
  };
  auto dz_fs = [&]() {
    const auto& d = a.st[dz];
    return d.count > 1 && d.t_last > d.t_first ? static_cast<double>(d.count - 1) / (d.t_last - d.t_first) : 0.0;
  };
  // Each stream closes a point on its own (theta may run ahead of Delta Z); the point's analysis
  // is complete once both have closed it.
  std::map<int, PointAnalysis> pending;
  std::map<int, int> closed_count;
  auto close_stream = [&](std::size_t s, int index, double t1) {
    PointAnalysis& r = pending[index];
    r.index = index;
    if (s == theta) {
      r.t0 = a.st[theta].t0;
      r.t1 = t1;
      r.omega = a.omega.estimate();
      r.theta_count = a.st[theta].count;
      r.invalid_theta = a.st[theta].invalid;
    } else {
      r.dz_count = a.st[dz].count;
      r.invalid_dz = a.st[dz].invalid;
      const double fs = dz_fs();
      if (a.welch && a.welch->samples() >= 8 && fs > 0.0) r.spectrum = rescale(a.welch->spectrum(), fs);
      if (a.lockin_n > 0) {
        r.drive_phase_rad = std::atan2(a.lockin_c, a.lockin_s);
        r.drive_amplitude_m = 2.0 * std::hypot(a.lockin_c, a.lockin_s) / a.lockin_n;
      } else {
        r.drive_phase_rad = std::nan("");
      }
    }
    if (++closed_count[index] < static_cast<int>(stream_count)) return;
    closed_count.erase(index);
    std::lock_guard lock(result_mutex_);
    results_[index] = std::move(r);
    pending.erase(index);
    result_cv_.notify_all();
  };

  auto pass = [&](std::size_t s, const Event& e) {
    Analysis::Stream& x = a.st[s];
    switch (e.kind) {
      case Event::point:
        x = {};
        x.point = e.index;
        x.f_hz = e.f_hz;
        x.settling = true;
        x.next_live_t = e.t + options_.live_interval_s;
        if (s == theta) {
          {
            std::lock_guard lock(result_mutex_);
            settle = settle_;
            nperseg = psd_nperseg_;
          }
          a.settle.reset(settle);
        }
        break;
      case Event::open:
        if (x.point != e.index) {  // opened without a point event: take the index anyway
          x = {};
          x.point = e.index;
        }
        x.settling = false;
        x.in_window = true;
        x.t0 = e.t;
        x.count = x.invalid = 0;
        x.next_live_t = e.t + options_.live_interval_s;
        if (s == theta) a.omega.reset();
        if (s == dz) {
          analysis::WelchOptions o;
          o.fs = 1.0;
          o.nperseg = std::max<std::size_t>(nperseg, 1);
          a.welch = std::make_unique<analysis::StreamingWelch>(o);
          a.welch_segments_sent = 0;
          a.have_valid = false;
          a.lockin_c = a.lockin_s = a.lockin_n = 0.0;
        }
        break;
      case Event::close:
        if (s == dz && !x.in_window) a.welch.reset();  // closed without opening: no spectrum
        x.in_window = false;
        x.settling = false;
        close_stream(s, e.index, e.t);
        break;
    }
  };

  auto take = [&](std::size_t s, const hal::Sample& v) {
    Analysis::Stream& x = a.st[s];
    if (s == theta) {
      if (x.settling) {
        a.settle.add(v.t_s, v.value, v.valid);
        if (v.t_s >= x.next_live_t) {
          omega_frame(v.t_s, false);
          x.next_live_t = v.t_s + options_.live_interval_s;
        }
        return;
      }
      if (!x.in_window) return;
      a.omega.add(v.t_s, v.value, v.valid);
    } else {
      if (!x.in_window) return;
      if (v.valid && std::isfinite(v.value)) {
        a.last_valid_mm = v.value * 1e3;
        a.have_valid = true;
        const double ph = 2.0 * std::numbers::pi * x.f_hz * (v.t_s - x.t0);
        a.lockin_c += v.value * std::cos(ph);
        a.lockin_s += v.value * std::sin(ph);
        a.lockin_n += 1.0;
      }
      // Flagged samples hold the last valid value, as the batch spectrum does (a flaky laser
      // would otherwise leave no clean segment at all).
      if (a.have_valid) a.welch->add(a.last_valid_mm);
      if (a.welch->segments() > a.welch_segments_sent) {
        a.welch_segments_sent = a.welch->segments();
        const double fs = static_cast<double>(x.count) / std::max(1e-12, v.t_s - x.t_first);
        json p = spectrum_json(rescale(a.welch->spectrum(), fs));
        p["point"] = x.point;
        p["f_hz"] = x.f_hz;
        p["t_s"] = v.t_s;
        push_live({"live.spectrum", std::move(p)});
      }
    }
    if (x.count == 0) x.t_first = v.t_s;
    x.t_last = v.t_s;
    ++x.count;
    if (!v.valid) ++x.invalid;
    if (s == theta && v.t_s >= x.next_live_t) {
      omega_frame(v.t_s, true);
      x.next_live_t = v.t_s + options_.live_interval_s;
    }
  };

  while (running_.load(std::memory_order_relaxed)) {
    bool progress = false;
    const double h = horizon_s_.load(std::memory_order_acquire);
    cons.pull(analysis_events_);
    std::optional<double> theta_covered;
    for (std::size_t s = 0; s < stream_count; ++s) {
      const auto c = walk_stream(s, *analysis_rings_[s], cons, h, drained_s_[s], options_.delivery_latency_s,
                                   counters_[s], pass, take, 16384);
      if (c) progress = true;
      if (s == theta) theta_covered = c;
    }
    cons.trim();
    if (theta_covered) {
      std::lock_guard lock(result_mutex_);
      live_state_.theta_processed_s = std::max(live_state_.theta_processed_s, *theta_covered);
      live_state_.stationary = a.st[theta].settling && a.settle.stationary();
      live_state_.settle_omega = a.settle.last_omega();
      if (a.st[theta].in_window && settle.target_stderr_rad_s > 0.0) live_state_.window_omega = a.omega.estimate();
      result_cv_.notify_all();
    }
    if (!progress) {
      idle_sleep(consumer_idle, empties);
    } else {
      empties = 0;
    }
  }
}

void AcquisitionLoop::publisher_main() {
  LiveFrame f;
  while (running_.load(std::memory_order_relaxed)) {
    bool any = false;
    while (live_ring_.pop_one(f) || sweep_frame_ring_.pop_one(f)) {
      any = true;
      std::lock_guard lock(publish_mutex_);
      if (publish_) publish_(std::move(f));
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

}  // namespace rheovane::daemon::acq
