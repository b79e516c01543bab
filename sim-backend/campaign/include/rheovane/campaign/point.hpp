#pragma once
// One campaign point run to its end: the scene built with the spec's and the point's values (on
// one thread, so the result depends on nothing but the point), settled, driven; its start-up
// transient found (transient.hpp), then the observable averaged until its standard error meets
// [stop] target_se or the time runs out. The observable is the box probe's mean velocity v or the
// rig vane's mean omega, with its standard error from blocking (analysis::estimate_omega, as the
// daemon's omega).
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "rheovane/campaign/spec.hpp"
#include "rheovane/dem/observables.hpp"

namespace rheovane::campaign {

// Why a point stopped.
enum class StopReason { target_se, time, refused };
std::string_view to_string(StopReason r);
std::optional<StopReason> stop_reason_from(std::string_view s);

struct PointResult {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  std::string geometry;       // seed_box or rig
  std::string observable;     // v (d/t0) or omega (rad/s)
  std::string time_unit;      // t0 or s: the unit of every time below and of the spec's times
  double value = nan, stderr_ = nan;
  bool stderr_converged = false;
  double transient = nan;     // drive start to the cut (MSER-5); half the run when not found
  bool transient_found = false;
  double t_driven = 0.0;      // time run with the drive on
  double t_averaged = 0.0;    // time averaged over, after the cut
  double wall_s = 0.0;        // not part of the result's identity: everything else is bitwise repeatable
  double amplitude = 0.0;     // d (box) or m (rig)
  double frequency = 0.0;     // 1/t0 (box) or Hz (rig)
  double f1 = 0.0;            // sqrt(g/A)/2pi, same unit
  double injected_rate = nan, bottom_rate = nan, bulk_rate = nan;  // energy per t0, reduced units
  double bottom_share = nan;  // bottom / (bottom + bulk) of the dissipation over the averaged window
  double coordination = nan;
  double erot_over_etra = nan;
  StopReason stop = StopReason::time;
  std::string detail;  // the refusal's text, when refused
};

struct PointRun {
  PointResult result;
  std::optional<dem::Recorder> series;  // every sample, drive start on
  std::vector<std::string> notes;       // the scene's notes and the point's values
};

// Checks that the point's scene builds (every key read, every value in range). Throws SpecError
// naming the spec and the point.
void check_point(const CampaignSpec& spec, const Point& point);

// `between_samples` runs after every sample (the MPI master answers work requests there).
PointRun run_point(const CampaignSpec& spec, const Point& point, const std::function<void()>& between_samples = {});

}  // namespace rheovane::campaign
