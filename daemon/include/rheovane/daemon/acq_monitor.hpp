#pragma once
// What the acquisition loop knows right now about the live streams, for the supervisor's
// interlocks and suspenders (daemon/supervisor.hpp). The analysis thread refreshes it as it
// takes samples (at least every live_interval_s of sample time while samples flow); anyone may
// read it at any time (AcquisitionLoop::monitor(), a copy under a short lock). Values that are
// not known yet are empty optionals, never sentinels.
#include <array>
#include <cstdint>
#include <optional>

namespace rheovane::daemon::acq {

struct StreamMonitor {
  std::optional<double> newest_sample_s;   // stamp of the newest sample taken (rig clock)
  std::optional<double> newest_valid_s;    // stamp of the newest sample not flagged invalid
  // Rig-clock time up to which the stream's reader has emptied its driver: every sample stamped
  // before it has been taken. A sensor is silent for drained_to_s - newest_sample_s; a reader
  // that lags (a loaded host, a model running faster than real time) moves both together.
  std::optional<double> drained_to_s;
  std::uint64_t taken = 0;                 // samples taken since the loop started
  std::uint64_t invalid = 0;               // of which flagged invalid by the driver
  std::uint64_t lost = 0;                  // samples the driver reported lost (gaps, dropped frames)
  std::uint64_t read_errors = 0;           // read() calls that returned a non-ok status
};

struct LiveMonitor {
  double updated_at_s = 0.0;               // rig-clock time of this snapshot
  std::array<StreamMonitor, 2> streams{};  // indexed by StreamId: theta, dz
  // The drive line in Delta Z over the last ~0.2 s (lock-in at the current point's frequency):
  // the plate's displacement amplitude, m, and its acceleration (2 pi f)^2 A, m/s^2.
  std::optional<double> drive_frequency_hz;
  std::optional<double> drive_amplitude_m;
  std::optional<double> plate_acceleration_m_s2;
  // The vane's rolling angular velocity over the last ~0.2 s of theta, rad/s.
  std::optional<double> omega_rad_s;
  // Stamp of the newest sample in the drive and omega estimates above: they describe the ~0.2 s
  // before it (compare with updated_at_s: between sweeps in emulation no sample comes).
  std::optional<double> estimates_at_s;
};

}  // namespace rheovane::daemon::acq
