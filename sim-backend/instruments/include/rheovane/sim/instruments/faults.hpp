#pragma once
// Fault injection for the virtual instruments, set per scene ([faults.<instrument>] tables)
// or per test (set_faults() at run time). Count-based faults are deterministic; probability
// faults draw from a seeded generator so a failing run can be replayed.
#include <chrono>
#include <cstdint>
#include <string>

#include <toml++/toml.h>

namespace rheovane::sim::instruments {

struct LinkFaults {
  double drop_probability = 0.0;     // a reply (or a stream chunk) is never sent
  double garble_probability = 0.0;   // one byte of a reply/chunk is corrupted
  int drop_every = 0;                // streams: every Nth byte is lost (deterministic; 0: off)
  int garble_every = 0;              // streams: bit 7 of every Nth byte is flipped (0: off)
  std::chrono::milliseconds reply_delay{0};  // every reply is sent this late
  int disconnect_after = 0;          // close the connection after N commands (0: never); once
  bool refuse_connections = false;   // "unplugged": connections are accepted and closed at once
  std::string error_on;              // SCPI header pattern: such commands fail with error_code
  int error_code = -222;
  std::string error_message = "Data out of range";
  // Streaming instruments only.
  int sensor_error_code = 0;         // laser: value sent in place of readings (16370..16380); 0: off
  int sensor_error_every = 0;        // every Nth value replaced by sensor_error_code (0: all when code set)
  bool heartbeat_lost = false;       // encoder: stops heartbeat and PDOs (node silent)
  std::uint64_t seed = 1;
};

// Reads one [faults.<name>] table; unknown keys are an error naming the key.
LinkFaults parse_link_faults(const toml::table* table, const std::string& where);

}  // namespace rheovane::sim::instruments
