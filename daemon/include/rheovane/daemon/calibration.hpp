#pragma once
// The shaker's calibration from the rig's own sensor (issue 12 item 4): a sweep with the vane
// off at a fixed commanded amplitude, the plate's amplitude at each frequency measured by the
// laser (the drive line's lock-in that every point already has), and from it the mm-per-Vpp
// table the FunctionGenerator driver uses: g(f) = measured amplitude / Vpp sent, Vpp sent being
// the commanded amplitude over the table that drove the run. Mean and standard error over the
// repeats; written atomically, with the date and the method, to the file the config points to
// ([shaker] calibration_file; the wire emulation's default is <runs_dir>/shaker-calibration.toml).
// The driver reads it at the daemon's next start: a sweep never changes tables half-way.
#include <atomic>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "rheovane/daemon/config.hpp"
#include "rheovane/daemon/supervisor.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/drivers/calibration_table.hpp"

namespace rheovane::daemon {

// What the rig is driven with now and where a calibration goes.
struct ShakerCalibrationSetup {
  std::filesystem::path file;
  drivers::CalibrationTable driving;
  std::string origin;  // where `driving` came from (the file, the scene's [wire] shaker_gain, the config)
  double laser_rate_hz = 0.0;  // the laser's scan rate (0: unknown); its Nyquist frequency cannot be measured
};

// The parameters calibration.start (and a queue's calibration plan) takes.
const std::vector<std::string>& calibration_param_names();

struct CalibrationRequest {
  std::vector<double> frequencies_hz;
  double amplitude_mm = 0.01;  // commanded through the driving table
  double dwell_s = 1.0;
  double settle_s = 0.5;
  int repeats = 3;
};

// calibration.start's params (start_hz, stop_hz, step_hz | frequencies_hz, amplitude_mm, dwell_s,
// settle_s, repeats) -> the sweep it runs: the vane off (0 V), inside the driving table's band.
// Throws RpcError(invalid_params) naming the parameter.
SweepPlan calibration_plan(const jsonrpc::json& params, const DaemonConfig& config, const ShakerCalibrationSetup& setup,
                           CalibrationRequest& request);
// The table from the points of a finished calibration run (run_summary_json's points).
drivers::CalibrationFile calibration_from_points(const jsonrpc::json& points, const ShakerCalibrationSetup& setup,
                                                 double amplitude_mm, const std::string& date);

// Runs calibration.start: starts the sweep through the supervisor, then (on a thread of its own)
// waits for it and writes the table; the result goes out as calibration.finished.
class Calibrator {
 public:
  using Notify = SweepEngine::Notify;
  Calibrator(std::optional<ShakerCalibrationSetup> setup, SweepEngine& engine, Supervisor& supervisor, Notify notify);
  ~Calibrator();
  jsonrpc::json start(const jsonrpc::json& params, const DaemonConfig& config, const Requester& who);
  [[nodiscard]] jsonrpc::json status() const;
  [[nodiscard]] const std::optional<ShakerCalibrationSetup>& setup() const { return setup_; }

 private:
  void finish(const std::string& run_id, double amplitude_mm);

  std::optional<ShakerCalibrationSetup> setup_;
  SweepEngine& engine_;
  Supervisor& supervisor_;
  Notify notify_;
  mutable std::mutex mutex_;
  jsonrpc::json last_;  // the last calibration's result (or why it failed)
  std::atomic<bool> stopping_{false};
  std::thread worker_;
};

}  // namespace rheovane::daemon
