#pragma once
// The live.signals frames: theta(t) and Delta Z(t) as they come in, for a chart a minute wide.
// The analysis thread adds every sample it takes; about ten times a second of sample time a
// frame goes out with each stream's samples since the previous frame, reduced to a bounded
// count of time bins, each with its minimum and maximum. Why min/max and not every Nth sample:
// Delta Z at 1.5 kHz carries the drive at 30-700 Hz, and every Nth sample of it aliases the
// drive into a slow wave that is not there; the bin's extremes draw the envelope (the
// amplitude, a rattle, a period doubling's alternating peaks) without inventing one. theta
// (200 Hz) moves little within a bin, so its min and max stay close to the line itself.
#include <array>
#include <cstddef>
#include <vector>

#include <nlohmann/json.hpp>

namespace rheovane::daemon::acq {

// One stream's bins on a fixed time grid (bin_s wide, aligned to multiples of bin_s).
class SignalBins {
 public:
  SignalBins(double bin_s, double scale);
  // A sample; an invalid or non-finite one is only counted (a gap in the chart, not a spike).
  void add(double t_s, double value, bool valid);
  // The closed bins (the open one stays for the next frame) as {t_s, min, max, samples,
  // invalid}: t_s is the bin's middle, samples and invalid count what the bins cover.
  [[nodiscard]] nlohmann::json take();
  [[nodiscard]] std::size_t closed() const { return t_.size(); }

 private:
  void close_open_bin();

  double bin_s_, scale_;
  long long restart_bins_;  // a stamp this many bins (1 s) before the open one: a new timebase
  bool open_ = false;
  long long open_index_ = 0;  // floor(t / bin_s) of the open bin
  double open_min_ = 0.0, open_max_ = 0.0;
  std::size_t open_samples_ = 0, open_invalid_ = 0;
  std::vector<double> t_, min_, max_;
  std::size_t samples_ = 0, invalid_ = 0;  // of the closed bins, since the last take()
  std::size_t invalid_pending_ = 0;        // invalid samples before any bin was opened
};

struct SignalsOptions {
  double frame_s = 0.1;               // sample time between frames: about 10 frames/s
  std::size_t bins_per_frame = 10;    // per stream: theta 2 samples a bin, Delta Z 15 (10 ms)
};

// Both streams' bins and when the next frame is due.
class LiveSignals {
 public:
  // streams: theta (rad, sent as rad) and Delta Z (m, sent as mm), in StreamId order.
  explicit LiveSignals(SignalsOptions options = {});
  // Takes one sample of stream s; true when a frame is due (this stream's stamp passed the
  // frame's end, or one stream holds four frames' worth of bins: the hard bound per frame).
  bool add(std::size_t s, double t_s, double value, bool valid);
  // The frame's params: {t_s, frame_s, bin_s, theta: {unit, ...bins}, dz: {unit, ...bins}}.
  [[nodiscard]] nlohmann::json take_frame();
  [[nodiscard]] std::size_t max_bins_per_stream() const { return 4 * options_.bins_per_frame; }

 private:
  SignalsOptions options_;
  std::array<SignalBins, 2> bins_;
  bool started_ = false;
  double next_frame_t_ = 0.0, newest_t_ = 0.0;
};

}  // namespace rheovane::daemon::acq
