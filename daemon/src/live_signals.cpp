#include "rheovane/daemon/live_signals.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace rheovane::daemon::acq {

using nlohmann::json;

namespace {
// A stamp this much older than the newest is a new timebase, not a late sample (the streams'
// delivery latency is well under a second).
constexpr double restart_s = 1.0;
}  // namespace

SignalBins::SignalBins(double bin_s, double scale)
    : bin_s_(bin_s), scale_(scale), restart_bins_(static_cast<long long>(std::ceil(restart_s / bin_s))) {}

void SignalBins::close_open_bin() {
  if (!open_) return;
  t_.push_back((static_cast<double>(open_index_) + 0.5) * bin_s_);
  min_.push_back(open_min_);
  max_.push_back(open_max_);
  samples_ += open_samples_;
  invalid_ += open_invalid_;
  open_ = false;
}

void SignalBins::add(double t_s, double value, bool valid) {
  // The bin a stamp falls in; a stamp older than the open bin (out of order) joins the open one.
  const auto index = static_cast<long long>(std::floor(t_s / bin_s_));
  // A later bin closes the open one; so does a stamp far older than it (a new timebase: a rig
  // restarted its clock), which must not be folded into the open bin.
  if (open_ && (index > open_index_ || index < open_index_ - restart_bins_)) close_open_bin();
  const double v = value * scale_;
  const bool usable = valid && std::isfinite(v);
  if (!open_) {
    if (!usable) {
      ++invalid_pending_;
      return;
    }
    open_ = true;
    open_index_ = index;
    open_min_ = open_max_ = v;
    open_samples_ = 1;
    open_invalid_ = invalid_pending_;
    invalid_pending_ = 0;
    return;
  }
  if (usable) {
    open_min_ = std::min(open_min_, v);
    open_max_ = std::max(open_max_, v);
    ++open_samples_;
  } else {
    ++open_invalid_;
  }
}

json SignalBins::take() {
  json j = {{"t_s", t_}, {"min", min_}, {"max", max_}, {"samples", samples_}, {"invalid", invalid_}};
  t_.clear();
  min_.clear();
  max_.clear();
  samples_ = invalid_ = 0;
  return j;
}

LiveSignals::LiveSignals(SignalsOptions options)
    : options_(options),
      bins_{SignalBins(options.frame_s / static_cast<double>(std::max<std::size_t>(options.bins_per_frame, 1)), 1.0),
            SignalBins(options.frame_s / static_cast<double>(std::max<std::size_t>(options.bins_per_frame, 1)), 1e3)} {}

bool LiveSignals::add(std::size_t s, double t_s, double value, bool valid) {
  if (s >= bins_.size()) return false;
  bins_[s].add(t_s, value, valid);
  if (started_ && t_s < newest_t_ - restart_s) {
    // The clock went back by more than any reordering (a new timebase): the grid starts again,
    // and the frame goes out now so that no frame mixes the two timebases.
    newest_t_ = t_s;
    next_frame_t_ = t_s + options_.frame_s;
    return true;
  }
  if (!started_) {
    started_ = true;
    next_frame_t_ = t_s + options_.frame_s;
  }
  newest_t_ = std::max(newest_t_, t_s);
  if (t_s >= next_frame_t_) {
    // On a fixed grid of frame_s, so that a stream ahead of the other does not stretch a frame;
    // after a gap in the samples the grid starts again from this one.
    next_frame_t_ += options_.frame_s;
    if (next_frame_t_ <= t_s) next_frame_t_ = t_s + options_.frame_s;
    return true;
  }
  return bins_[s].closed() >= max_bins_per_stream();
}

json LiveSignals::take_frame() {
  const double bin_s = options_.frame_s / static_cast<double>(std::max<std::size_t>(options_.bins_per_frame, 1));
  json theta = bins_[0].take(), dz = bins_[1].take();
  theta["unit"] = "rad";
  dz["unit"] = "mm";
  return {{"t_s", newest_t_}, {"frame_s", options_.frame_s}, {"bin_s", bin_s}, {"theta", theta}, {"dz", dz}};
}

}  // namespace rheovane::daemon::acq
