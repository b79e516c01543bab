#pragma once
// Counts the frames missing from a periodic CANopen PDO stream (the encoder's TPDO1 on its event
// timer). A CiA 406 position PDO carries no sequence number, so the count comes from timing:
// frames are expected on a grid of one period from an anchor frame, and the deficit (frames due
// minus frames seen) is a loss only once it has persisted for `confirm_s`. That makes a late
// burst (a sender catching up, a loaded host delivering several frames at once) cost nothing,
// while a frame that never came stays missing and is counted once. The grid re-anchors on an
// on-time frame every second (the two clocks drift) and whenever frames run ahead of it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>

namespace rheovane::drivers {

class PdoGapCounter {
 public:
  explicit PdoGapCounter(double period_s, double confirm_s = 0.1) : period_s_(period_s), confirm_s_(confirm_s) {}

  // Forget the grid (after a setup or a lost link: the stream starts again).
  void reset() {
    anchor_s_.reset();
    pending_since_s_.reset();
  }

  // A frame received at t_s; returns the frames confirmed lost before it (usually 0).
  std::uint32_t on_frame(double t_s) {
    if (!anchor_s_ || !(period_s_ > 0.0)) {
      anchor(t_s);
      return 0;
    }
    ++seen_;
    const double phase = (t_s - *anchor_s_) / period_s_;
    const auto due = static_cast<std::int64_t>(std::llround(phase));
    const std::int64_t deficit = due - seen_ - confirmed_;
    if (deficit < 0) {  // ahead of the grid: the grid was late
      anchor(t_s);
      return 0;
    }
    if (deficit == 0) {
      pending_since_s_.reset();
      if (t_s - *anchor_s_ > regrid_s && std::abs(phase - static_cast<double>(due)) < 0.25) anchor(t_s);
      return 0;
    }
    if (!pending_since_s_) {
      pending_since_s_ = t_s;
      pending_min_ = deficit;
    }
    pending_min_ = std::min(pending_min_, deficit);
    if (t_s - *pending_since_s_ < confirm_s_) return 0;
    const auto lost = static_cast<std::uint32_t>(pending_min_);
    confirmed_ += pending_min_;
    pending_since_s_.reset();
    return lost;
  }

 private:
  static constexpr double regrid_s = 1.0;
  void anchor(double t_s) {
    anchor_s_ = t_s;
    seen_ = confirmed_ = 0;
    pending_since_s_.reset();
  }

  double period_s_, confirm_s_;
  std::optional<double> anchor_s_;
  std::int64_t seen_ = 0, confirmed_ = 0;
  std::optional<double> pending_since_s_;
  std::int64_t pending_min_ = 0;
};

}  // namespace rheovane::drivers
