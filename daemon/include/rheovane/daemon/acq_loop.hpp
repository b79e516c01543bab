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
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/series.hpp"
#include "rheovane/analysis/welch.hpp"
#include "rheovane/daemon/acq_events.hpp"
#include "rheovane/daemon/acq_monitor.hpp"
#include "rheovane/daemon/acq_ring.hpp"
#include "rheovane/daemon/acq_rt.hpp"
#include "rheovane/daemon/acq_settle.hpp"
#include "rheovane/hal/clock.hpp"
#include "rheovane/hal/instruments.hpp"

namespace rheovane::daemon {
using json = nlohmann::json;
}

namespace rheovane::daemon::acq {

enum class StreamId : std::uint8_t { theta = 0, dz = 1 };
inline constexpr std::array<const char*, stream_count> stream_names{"theta", "dz"};

struct LoopOptions {
  std::size_t storage_ring_samples = std::size_t{1} << 18;   // per stream: ~3 min at 1.5 kHz
  std::size_t analysis_ring_samples = std::size_t{1} << 16;  // per stream
  std::size_t live_ring_frames = 256;
  std::size_t read_batch = 2048;                              // samples per driver read
  // A thread that found nothing to do sleeps idle_poll, doubling on each empty turn up to
  // busy_poll_max while a sweep runs (its latency) or idle_poll_max between sweeps (its cost).
  std::chrono::microseconds idle_poll{250};
  std::chrono::microseconds busy_poll_max{2000};
  std::chrono::microseconds idle_poll_max{50000};
  // A stream counts as complete up to (drained mark - this) even before a later sample shows
  // it: the fallback for a stream that stopped. Events are normally passed by the first sample
  // stamped after them, so this only needs to exceed the longest delivery delay (bursts).
  double delivery_latency_s = 1.0;
  double live_interval_s = 0.05;  // sample time between rolling-omega frames (before decimation)
  double monitor_block_s = 0.05;  // the live monitor's rolling estimates move every block (4 blocks)
  std::size_t psd_nperseg = 1024;
  SettleOptions settle;
  RtOptions rt;
  // Benchmark probe: called by the storage thread after each batch it takes from a stream, with
  // the newest stamp of the batch (empty in the daemon: one branch per batch).
  std::function<void(std::size_t stream, double newest_t_s)> storage_probe;
};

// Per-stream counters, written by one thread each and read by anyone (relaxed atomics).
// Storage and analysis never drop a sample (a full ring makes the reader wait, counted in
// backpressure_waits), so there is no drop counter; what the device lost is `lost`.
struct StreamCounters {
  std::atomic<std::uint64_t> read{0};               // samples taken from the driver
  std::atomic<std::uint64_t> invalid{0};            // flagged by the driver (kept)
  std::atomic<std::uint64_t> lost{0};               // reported lost by the driver (gaps, dropped frames)
  std::atomic<std::uint64_t> out_of_order{0};       // stamp older than its predecessor (kept)
  std::atomic<std::uint64_t> backpressure_waits{0}; // reader waited for storage/analysis space
  std::atomic<std::uint64_t> late{0};               // arrived after its window was closed
  std::atomic<std::uint64_t> read_errors{0};        // read() returned a non-ok status
  std::atomic<double> newest_s{0.0};                // stamp of the newest sample read (read > 0)
  std::atomic<double> newest_valid_s{0.0};          // of the newest valid one (read > invalid)
};

// What the analysis thread concluded about one point's acquisition window.
struct PointAnalysis {
  int index = -1;
  double t0 = 0.0, t1 = 0.0;
  analysis::OmegaEstimate omega;
  analysis::Spectrum spectrum;  // mm^2/Hz, fs from the window's own timestamps
  std::size_t theta_count = 0, dz_count = 0, invalid_theta = 0, invalid_dz = 0;
  std::size_t lost_theta = 0, lost_dz = 0;  // samples the drivers reported lost during the window
  double drive_phase_rad = 0.0;  // phase of the f line in Delta Z at t0 (lock-in), NaN if none
  double drive_amplitude_m = 0.0;
};

// Live state for the sweep thread's decisions (settling, early end).
struct LiveState {
  std::optional<double> theta_processed_s;  // newest theta stamp the analysis thread has covered
  bool stationary = false;
  double settle_omega = 0.0;
  analysis::OmegaEstimate window_omega;
};

// One point's records, one per stream (StreamId order), as storage cut them from the window.
using WindowRecords = std::array<analysis::Series, stream_count>;

// What the loop produced for one point, as the storage thread hands it to the sink. `index` is
// the point index the sweep gave with its phase events: the loop matches a point's windows and
// its release (store_point) by it and interprets nothing else; pairing it with the sweep's own
// account of the point is the sink's business (RunPointSink in the daemon).
struct PointRecord {
  int index = -1;
  // false: released without its window (none was opened: a refused setpoint; or it was given
  // up: an abort that could not wait for it). `samples` are empty then.
  bool has_window = false;
  WindowRecords samples;  // each sample's stamp, value and valid flag, for (t0, t1]
  // The window's analysis as the sweep had it from wait_point (spectrum, omega, the window's
  // counts and lost samples); nullopt when it did not complete.
  std::optional<PointAnalysis> analysis;
};

// Where a point's records go (the run file in the daemon; a recording or throttled sink in
// tests). Called from the storage thread only, one record at a time; may throw (the message is
// kept for storage_error()).
class PointSink {
 public:
  virtual ~PointSink() = default;
  virtual void write_point(PointRecord&& record) = 0;
};

// A live frame handed to the publisher: the notification's method and params.
struct LiveFrame {
  std::string method;  // live.omega | live.spectrum | live.point | live.sweep
  json params;
};
using LivePublish = std::function<void(LiveFrame&&)>;

class AnalysisBoard;
class AnalysisConsumer;
class StorageBoard;
class StorageConsumer;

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
  // sample as it arrives, so a stream that keeps running fills no ring, and lets every thread
  // sleep longer when there is nothing to do; it first waits (200 ms at most) until the sweep
  // frames already pushed have been published, so the run's last live.point goes out before
  // the sweep's end is announced. idle(false), before a sweep's first event, brings the
  // horizon back to now.
  void set_idle(bool idle);
  // The analysis of a closed window, or nullopt after `timeout`.
  std::optional<PointAnalysis> wait_point(int index, std::chrono::milliseconds timeout);
  // Blocks until the analysis thread has taken theta up to t_s (or timeout); returns the state.
  LiveState wait_live(double t_s, std::chrono::milliseconds timeout);
  // Releases point `index` to storage: the storage thread hands its record (with `analysis`) to
  // the sink once both streams have closed its window. has_window = false: the point never
  // opened a window (a refused setpoint), or its window is given up (an abort that could not
  // wait for it): the record goes without samples, at once.
  void store_point(int index, std::optional<PointAnalysis> analysis, bool has_window = true);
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

  // What the loop knows now about the live streams (a thread-safe copy; any thread).
  [[nodiscard]] LiveMonitor monitor() const;

  [[nodiscard]] const StreamCounters& counters(StreamId s) const { return counters_[static_cast<int>(s)]; }
  [[nodiscard]] std::uint64_t live_dropped() const { return live_dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t points_stored() const;
  [[nodiscard]] RtReport rt_report() const;
  [[nodiscard]] json counters_json() const;

 private:
  void reader_main(std::size_t s);
  void storage_main();
  void analysis_main();
  void publisher_main();
  void post(const PhaseEvent& e);
  bool push_lossless(SpscRing<hal::Sample>& ring, std::span<const hal::Sample> batch, StreamCounters& c);
  void count_batch(std::span<const hal::Sample> batch, const hal::ReadResult& r, StreamCounters& c, double& last_t);
  // Sleeps after a turn with nothing to do; `empties` counts such turns in a row.
  void idle_wait(int& empties) const;
  [[nodiscard]] StreamFeed feed(std::size_t s, bool to_storage);

  hal::Clock& clock_;
  std::array<hal::SampleStream*, stream_count> streams_;
  LoopOptions options_;
  std::mutex publish_mutex_;  // publisher thread vs. set_publisher: not on the acquisition path
  LivePublish publish_;

  std::array<StreamCounters, stream_count> counters_;
  std::array<std::unique_ptr<SpscRing<hal::Sample>>, stream_count> storage_rings_, analysis_rings_;
  // Newest time each reader had drained its device to (all samples stamped <= it are pushed);
  // -inf before its first drain: a lower bound, nothing is known complete.
  std::array<std::atomic<double>, stream_count> drained_s_{};
  std::atomic<double> horizon_s_;
  std::atomic<bool> idle_{false};
  EventQueue storage_events_, analysis_events_;
  std::uint32_t run_ = 0;  // runs begun (sweep thread only); stamped on every phase event

  // Analysis -> publisher, lossy. Two producers (analysis thread, sweep thread) -> two rings.
  SpscRing<LiveFrame> live_ring_{256}, sweep_frame_ring_{64};
  std::mutex sweep_frame_mutex_;  // sweep thread vs. API threads pushing sweep frames
  std::atomic<std::uint64_t> live_dropped_{0};
  std::atomic<std::uint64_t> sweep_frames_pushed_{0}, sweep_frames_published_{0};

  std::unique_ptr<AnalysisBoard> analysis_board_;  // analysis -> sweep thread, monitor
  std::unique_ptr<StorageBoard> storage_board_;    // sweep thread <-> storage thread

  std::atomic<bool> running_{false};
  std::vector<std::thread> threads_;
  // The readers' RT report: written by the first reader, read by start() and rt_report().
  mutable std::mutex rt_mutex_;
  std::condition_variable rt_cv_;
  bool rt_reported_ = false;
  RtReport rt_report_;
};

}  // namespace rheovane::daemon::acq
