#pragma once
// A timestamped sample from a sensor stream. Invalid samples (out of range, garbled frame,
// lost heartbeat) are kept and flagged, never silently dropped.
#include <cstdint>

namespace rheovane::hal {

struct Sample {
  double t_s = 0.0;    // on the clock's timebase (monotonic or simulation), seconds
  double value = 0.0;  // SI: rad for angles, m for displacements
  bool valid = true;
  // Samples the device lost just before this one (a gap in its frames, an overflowing buffer):
  // counted by the acquisition loop per stream and per point, never invented as values.
  std::uint32_t lost_before = 0;
};

// Result of draining a stream into a caller-owned buffer: no allocation on the RT path.
struct ReadResult {
  std::uint8_t status_code = 0;  // hal::Status as an integer, to keep this POD
  std::uint32_t count = 0;       // samples written into the buffer
  bool more = false;             // true when the buffer filled before the stream was drained
};

}  // namespace rheovane::hal
