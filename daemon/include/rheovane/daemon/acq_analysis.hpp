#pragma once
// The acquisition loop's analysis side: the board it shares with the sweep thread and the
// supervisor (results per point, the live state for settling decisions, the rolling drive and
// omega estimates of the live monitor), and the consumer that the analysis thread runs over both
// streams (streaming omega and Welch over each window, the stationarity test before it, the
// drive-phase lock-in, the live frames: rolling omega, spectra, and theta(t) and Delta Z(t)).
#include <array>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string_view>
#include <tuple>
#include <utility>

#include "rheovane/analysis/streaming.hpp"
#include "rheovane/daemon/acq_loop.hpp"
#include "rheovane/daemon/acq_rolling.hpp"
#include "rheovane/daemon/live_signals.hpp"

namespace rheovane::daemon::acq {

// The rolling estimates of the live monitor, as of the newest sample the analysis took.
struct DriveEstimate {
  std::optional<double> frequency_hz, amplitude_m, acceleration_m_s2, omega_rad_s;
  std::optional<double> at_s;  // stamp of the newest sample in them
};

// Analysis thread -> sweep thread (and any reader of the monitor). One short lock each way.
class AnalysisBoard {
 public:
  // A new run: forgets the last run's results and takes the run's settings.
  void configure(std::size_t nperseg, const SettleOptions& settle);
  [[nodiscard]] std::pair<SettleOptions, std::size_t> settings() const;
  void post_result(PointAnalysis&& result);
  std::optional<PointAnalysis> wait_point(int index, std::chrono::milliseconds timeout);
  void post_live(const LiveState& state);
  LiveState wait_live(double t_s, std::chrono::milliseconds timeout);
  void post_drive(const DriveEstimate& drive);
  [[nodiscard]] DriveEstimate drive() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::map<int, PointAnalysis> results_;
  LiveState live_;
  DriveEstimate drive_;
  SettleOptions settle_;
  std::size_t nperseg_ = 1024;
};

// The analysis thread's state; walk_stream calls pass() and take() in stamp order.
class AnalysisConsumer {
 public:
  using Send = std::function<void(LiveFrame&&)>;
  AnalysisConsumer(const LoopOptions& options, AnalysisBoard& board, Send send);

  void pass(std::size_t s, const PhaseEvent& e);
  void take(std::size_t s, const hal::Sample& v);
  // After a turn over both streams: tells the sweep thread how far theta is covered (when
  // something moved or the coverage grew).
  void post_state(bool moved, std::optional<double> theta_covered);

 private:
  // Where a stream is in the current point: between points (before the first, after a close),
  // settling (point event to open: the stationarity test), acquiring (open to close: the window).
  enum class Phase { idle, settling, acquiring };
  // The live.omega frame's "phase".
  static std::string_view to_string(Phase p);

  // One stream's view of the current point.
  struct StreamPoint {
    int point = -1;
    Phase phase = Phase::idle;
    double f_hz = 0.0, t0 = 0.0;
    double t_first = 0.0, t_last = 0.0, next_live_t = 0.0;
    std::size_t count = 0, invalid = 0, lost = 0;
  };
  // A closed window, waiting for the other stream to close it too.
  struct Pending {
    PointAnalysis result;
    int closed = 0;
  };

  void on_point(std::size_t s, const PhaseEvent& e);
  void on_open(std::size_t s, const PhaseEvent& e);
  void on_close(std::size_t s, const PhaseEvent& e);
  void take_theta(const hal::Sample& v);
  void take_dz(const hal::Sample& v);
  void count(StreamPoint& x, const hal::Sample& v);
  void close_theta(PointAnalysis& r, double t1);
  void close_dz(PointAnalysis& r);
  void send_omega_frame(double t_s, Phase phase);
  void send_spectrum_frame(double t_s);
  void send_signals_frame();
  void update_drive(std::size_t s, const hal::Sample& v);
  [[nodiscard]] double dz_rate_hz() const;

  LoopOptions options_;
  AnalysisBoard& board_;
  Send send_;
  SettleOptions settle_opts_;
  std::size_t nperseg_ = 1024;

  std::array<StreamPoint, stream_count> st_;
  StationarityTest settle_;
  analysis::StreamingOmega omega_;
  std::unique_ptr<analysis::StreamingWelch> welch_;
  std::size_t welch_segments_sent_ = 0;
  std::optional<double> last_valid_mm_;  // flagged samples hold the last valid value in Welch
  double lockin_c_ = 0.0, lockin_s_ = 0.0, lockin_n_ = 0.0;
  std::map<std::pair<std::uint32_t, int>, Pending> pending_;  // by run, point index
  std::uint32_t run_ = 0;
  // The live monitor's rolling estimates, over every sample (settling and dwell alike).
  RollingLockIn drive_lockin_;
  RollingSlope omega_slope_;
  std::optional<double> drive_f_hz_;
  double next_drive_post_t_ = 0.0;
  std::optional<double> theta_covered_;
  // theta(t) and Delta Z(t) for the live.signals frames, over every sample taken.
  LiveSignals signals_;
};

}  // namespace rheovane::daemon::acq
