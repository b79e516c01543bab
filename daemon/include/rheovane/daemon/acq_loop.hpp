#pragma once
// The real-time acquisition loop. One reader thread per sensor stream drains the driver into
// single-producer single-consumer rings (no lock, no allocation); a storage thread and an
// analysis thread consume them; the analysis thread hands live frames to the publisher through
// a lossy ring. The sweep thread steers it with timestamped phase events (point begins,
// acquisition window opens, window closes) and a horizon, so every consumer cuts the same
// samples into the same windows whatever its lag.
//
// Backpressure policy:
//   - storage and analysis never drop: when their ring is full the reader stops draining the
//     device (whose own buffer absorbs the wait) and counts the wait in backpressure_waits;
//   - live subscribers may be decimated: a full live ring drops the frame and counts it.
// Timebase: samples keep the stamp the driver gave them on the rig clock's timebase (device
// time mapped to the monotonic clock on hardware, simulation time in emulation); a stamp older
// than its predecessor is counted in out_of_order and kept (storage keeps what arrived).
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/welch.hpp"
#include "rheovane/daemon/acq_ring.hpp"
#include "rheovane/daemon/acq_rt.hpp"
#include "rheovane/daemon/acq_settle.hpp"
#include "rheovane/daemon/run.hpp"
#include "rheovane/hal/clock.hpp"
#include "rheovane/hal/instruments.hpp"

namespace rheovane::daemon::acq {

enum class StreamId : std::uint8_t { theta = 0, dz = 1 };
inline constexpr std::size_t stream_count = 2;
inline constexpr std::array<const char*, stream_count> stream_names{"theta", "dz"};

struct LoopOptions {
  std::size_t storage_ring_samples = std::size_t{1} << 18;   // per stream: ~3 min at 1.5 kHz
  std::size_t analysis_ring_samples = std::size_t{1} << 16;  // per stream
  std::size_t live_ring_frames = 256;
  std::size_t read_batch = 2048;                              // samples per driver read
  std::chrono::microseconds idle_poll{250};                   // reader sleep when a read was empty
  // A stream counts as complete up to (drained mark - this) even before a later sample shows
  // it: the fallback for a stream that stopped. Events are normally passed by the first sample
  // stamped after them, so this only needs to exceed the longest delivery delay (bursts).
  double delivery_latency_s = 1.0;
  double live_interval_s = 0.05;  // sample time between rolling-omega frames (before decimation)
  std::size_t psd_nperseg = 1024;
  SettleOptions settle;
  RtOptions rt;
  // Benchmark probe: called by the storage thread after each batch it takes from a stream, with
  // the newest stamp of the batch (empty in the daemon: one branch per batch).
  std::function<void(std::size_t stream, double newest_t_s)> storage_probe;
};

// Per-stream counters, written by one thread each and read by anyone (relaxed atomics).
struct StreamCounters {
  std::atomic<std::uint64_t> read{0};               // samples taken from the driver
  std::atomic<std::uint64_t> invalid{0};            // flagged by the driver (kept)
  std::atomic<std::uint64_t> out_of_order{0};       // stamp older than its predecessor (kept)
  std::atomic<std::uint64_t> backpressure_waits{0}; // reader waited for storage/analysis space
  std::atomic<std::uint64_t> storage_dropped{0};    // must stay 0: storage never drops
  std::atomic<std::uint64_t> analysis_dropped{0};   // must stay 0: analysis never drops
  std::atomic<std::uint64_t> late{0};               // arrived after its window was closed
  std::atomic<std::uint64_t> read_errors{0};        // read() returned a non-ok status
};

// What the analysis thread concluded about one point's acquisition window.
struct PointAnalysis {
  int index = -1;
  double t0 = 0.0, t1 = 0.0;
  analysis::OmegaEstimate omega;
  analysis::Spectrum spectrum;  // mm^2/Hz, fs from the window's own timestamps
  std::size_t theta_count = 0, dz_count = 0, invalid_theta = 0, invalid_dz = 0;
  double drive_phase_rad = 0.0;  // phase of the f line in Delta Z at t0 (lock-in), NaN if none
  double drive_amplitude_m = 0.0;
};

// Live state for the sweep thread's decisions (settling, early end), as of `processed_s`.
struct LiveState {
  double theta_processed_s = -1.0;  // newest theta stamp the analysis thread has taken
  bool stationary = false;
  double settle_omega = 0.0;
  analysis::OmegaEstimate window_omega;
};

// Where a point's stored samples go (RunWriter in the daemon; a throttled sink in tests).
class PointSink {
 public:
  virtual ~PointSink() = default;
  virtual void write_point(const PointResult& point) = 0;
};

// A live frame handed to the publisher: the notification's method and params.
struct LiveFrame {
  std::string method;  // live.omega | live.spectrum | live.point | live.sweep
  json params;
};
using LivePublish = std::function<void(LiveFrame&&)>;

class AcquisitionLoop {
 public:
  AcquisitionLoop(hal::Clock& clock, hal::SampleStream& theta, hal::SampleStream& dz, LoopOptions options,
                  LivePublish publish = {});
  ~AcquisitionLoop();  // stops and joins every thread
  AcquisitionLoop(const AcquisitionLoop&) = delete;
  AcquisitionLoop& operator=(const AcquisitionLoop&) = delete;

  // Starts the reader, storage, analysis and publisher threads; logs which RT measures applied.
  void start();
  void stop();

  // --- Sweep thread: phase events take effect for samples stamped after t_s, and must be
  // posted before the horizon passes t_s.
  void begin_run(PointSink* sink, std::size_t psd_nperseg, const SettleOptions& settle);
  void begin_point(int index, double f_hz, double t_s);
  void open_window(int index, double t_s);
  void close_window(int index, double t_s);
  // Consumers take samples stamped <= horizon only: the sweep thread promises no event earlier.
  void set_horizon(double t_s);
  // Between sweeps no event can come: idle(true) lets the consumers take (and discard) every
  // sample as it arrives, so a stream that keeps running fills no ring; idle(false), before a
  // sweep's first event, brings the horizon back to now.
  void set_idle(bool idle);
  // The analysis of a closed window, or nullopt after `timeout`.
  std::optional<PointAnalysis> wait_point(int index, std::chrono::milliseconds timeout);
  // Blocks until the analysis thread has taken theta up to t_s (or timeout); returns the state.
  LiveState wait_live(double t_s, std::chrono::milliseconds timeout);
  // The sweep's summary for a point, written with the stored samples by the storage thread.
  // has_window = false: the point never opened a window (a refused setpoint), write it alone.
  void store_point(const PointSummary& summary, const analysis::Spectrum& spectrum, bool has_window = true);
  // Waits until `points` points are written (or timeout; false then), detaches the sink, and waits
  // (again up to timeout) for a write still under way. Then the sink may go unless sink_in_use().
  bool end_run(std::size_t points, std::chrono::milliseconds timeout);
  // True while the storage thread is inside the sink's write_point: the sink must stay alive.
  [[nodiscard]] bool sink_in_use() const;
  // An exception the sink threw (storage failure), empty when none.
  [[nodiscard]] std::string storage_error() const;
  // Pushes a sweep-level live frame (progress, running f1/f2) through the lossy live ring.
  void publish_sweep_frame(LiveFrame&& frame);
  // Replaces the publisher (the daemon wires it to the live hub once the server exists).
  void set_publisher(LivePublish publish);

  [[nodiscard]] const StreamCounters& counters(StreamId s) const { return counters_[static_cast<int>(s)]; }
  [[nodiscard]] std::uint64_t live_dropped() const { return live_dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t points_stored() const { return points_stored_.load(); }
  [[nodiscard]] const RtReport& rt_report() const { return rt_report_; }
  [[nodiscard]] json counters_json() const;

 private:
  struct Event {
    enum Kind : std::uint8_t { point, open, close } kind = point;
    int index = 0;
    double t = 0.0;
    double f_hz = 0.0;
  };
  struct Consumer;  // per-consumer event cursor and window state
  class Analysis;   // the analysis thread's streaming state

  void reader_main(int s);
  void storage_main();
  void analysis_main();
  void publisher_main();
  void post(const Event& e);
  bool push_lossless(SpscRing<hal::Sample>& ring, std::span<const hal::Sample> batch, StreamCounters& c);

  hal::Clock& clock_;
  std::array<hal::SampleStream*, stream_count> streams_;
  LoopOptions options_;
  std::mutex publish_mutex_;  // publisher thread vs. set_publisher: not on the acquisition path
  LivePublish publish_;

  std::array<StreamCounters, stream_count> counters_;
  std::array<std::unique_ptr<SpscRing<hal::Sample>>, stream_count> storage_rings_, analysis_rings_;
  // Newest time each reader had drained its device to (all samples stamped <= it are pushed).
  std::array<std::atomic<double>, stream_count> drained_s_{};
  std::atomic<double> horizon_s_{-1e300};
  SpscRing<Event> storage_events_{1024}, analysis_events_{1024};
  std::mutex post_mutex_;  // sweep thread vs. API threads posting: not on the acquisition path

  // Analysis -> publisher, lossy. Two producers (analysis thread, sweep thread) -> two rings.
  SpscRing<LiveFrame> live_ring_{256}, sweep_frame_ring_{64};
  std::atomic<std::uint64_t> live_dropped_{0};

  // Analysis -> sweep thread.
  mutable std::mutex result_mutex_;
  std::condition_variable result_cv_;
  std::map<int, PointAnalysis> results_;
  LiveState live_state_;

  // Sweep thread -> storage thread.
  mutable std::mutex store_mutex_;
  std::condition_variable store_cv_;
  struct Summary {
    PointSummary summary;
    analysis::Spectrum spectrum;
    bool has_window = true;
  };
  std::map<int, Summary> summaries_;
  PointSink* sink_ = nullptr;
  bool sink_busy_ = false;  // guarded by store_mutex_
  std::string storage_error_;
  std::atomic<std::uint64_t> points_stored_{0};

  std::atomic<bool> running_{false};
  std::vector<std::thread> threads_;
  std::unique_ptr<Analysis> analysis_;
  std::size_t psd_nperseg_ = 1024;
  SettleOptions settle_;
  RtReport rt_report_;
};

}  // namespace rheovane::daemon::acq
