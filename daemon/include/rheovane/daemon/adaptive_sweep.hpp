#pragma once
// Where a sweep's next point goes. The sweep engine asks a PointSource for the next frequency
// and hands it back every finished point, so the engine's loop (setpoints, settle, acquire,
// store) is the same for a uniform grid and for an adaptive sweep.
//
// GridPoints: the plan's frequencies, repeats passes over them (today's sweep).
// AdaptivePoints: the plan's frequencies as a coarse pass, then bracketing on the measured curve:
// each target (f1, f_max, f2 as detect_transitions defines them) has a bracket, the two
// neighbouring frequencies its crossing lies between. While the bracket's half width dominates
// the target's error the bracket is narrowed (a secant step just past the interpolated crossing,
// bisection when a secant step did not halve it); once the bootstrap spread (omega's own
// noise) dominates, the point whose error moves the crossing most (a bracket end or the maximum,
// which sets the threshold) is repeated. It stops when every target is within its tolerance,
// when a target cannot be found or improved, or at the point or rig-time budget; the outcome
// says which, and why, per target. Why bisection rather than a model fit: docs/performance/plans.md.
#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rheovane/daemon/run.hpp"

namespace rheovane::daemon {

struct PlannedPoint {
  double frequency_hz = 0.0;
  int repeat = 0;      // how many times this frequency was measured before
  std::string reason;  // stored with the point: why it was chosen
};

class PointSource {
 public:
  virtual ~PointSource() = default;
  // The next point to measure; nullopt when the sweep is done.
  virtual std::optional<PlannedPoint> next() = 0;
  // A finished point (not a discarded one: that one is redone, and not reported).
  virtual void record(const PointSummary& point) = 0;
  // What the plan's end looks like now (adaptive: why it stopped, each target); null for a grid.
  [[nodiscard]] virtual json outcome() const = 0;
};

// How many points the plan will take at most (progress totals, the answer to sweep.start).
std::size_t planned_points(const SweepPlan& plan);
std::unique_ptr<PointSource> make_point_source(const SweepPlan& plan);

// The adaptive sweep's verdict on one target.
enum class TargetStatus { found, refining, not_found, noise_limited };
std::string_view to_string(TargetStatus s);
// Why the adaptive sweep stopped. none: it has not (yet): the run ended first (abort, fault).
enum class AdaptiveStop { none, tolerance, not_found, noise_limited, point_budget, time_budget };
std::string_view to_string(AdaptiveStop s);

class AdaptivePoints final : public PointSource {
 public:
  explicit AdaptivePoints(const SweepPlan& plan);
  std::optional<PlannedPoint> next() override;
  void record(const PointSummary& point) override;
  [[nodiscard]] json outcome() const override;

  // Repeats of one frequency the sweep will take at most: beyond it the point is noise-limited.
  static constexpr int max_repeats = 6;

  struct Verdict {
    TransitionTarget target = TransitionTarget::f1;
    double tolerance_hz = 0.0;
    TargetStatus status = TargetStatus::refining;
    std::optional<double> value_hz, error_hz;
    std::string why;                     // for not_found / noise_limited; the plan for refining
    std::optional<PlannedPoint> proposal;  // refining: the point that helps most
    std::optional<double> bracket_hz;      // the bracket's width when the proposal narrows it
  };
  // Each target's state on the points so far (public for the tests and the bench).
  [[nodiscard]] std::vector<Verdict> verdicts() const;

 private:
  [[nodiscard]] int repeats_at(double f_hz) const;
  [[nodiscard]] std::vector<analysis::SweepPoint> raw_points() const;
  // The verdicts on the points so far, given their transitions (computed once per decision: the
  // bootstrap is the cost).
  [[nodiscard]] std::vector<Verdict> verdicts_on(const std::vector<analysis::SweepPoint>& raw,
                                                 const analysis::Transitions& tr) const;
  bool add_midpoints();
  // The width of the target's bracket at its last narrowing step (a secant step that did not
  // halve it makes the next one a bisection).
  [[nodiscard]] std::optional<double> last_bracket(TransitionTarget t) const;
  [[nodiscard]] double mean_point_s() const;
  std::optional<PlannedPoint> stop(AdaptiveStop why, std::string detail);

  SweepPlan plan_;
  std::vector<double> coarse_;
  std::size_t coarse_next_ = 0;
  std::size_t second_pass_ = 0;  // midpoints added to coarse_ after a coarse pass with no motion
  std::vector<PointSummary> curve_;  // the finished points with an omega
  std::size_t points_ = 0;           // every finished point
  double rig_s_ = 0.0;               // their settle + dwell
  std::map<TransitionTarget, double> last_bracket_hz_;
  AdaptiveStop stop_ = AdaptiveStop::none;
  std::string stop_detail_;
};

}  // namespace rheovane::daemon
