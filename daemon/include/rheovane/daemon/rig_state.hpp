#pragma once
// The rig's state machine: the one place that says what the rig is doing and what may happen
// next. Pure: events in, a transition (new state, actions for the shell to carry out, the
// reason) out; no threads, no instruments. Every part of the daemon goes through it (the sweep,
// the RPC methods, signals, interlocks and suspenders), via the Supervisor (supervisor.hpp),
// which owns one. The table in rig_state.cpp is the whole behaviour; docs/SAFETY.md draws it.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace rheovane::daemon {

enum class RigState : std::uint8_t { idle, arming, running, paused, suspended, finishing, faulted };

enum class RigEvent : std::uint8_t {
  start,            // sweep.start accepted: the run is being set up
  armed,            // the run's first setpoints are applied
  pause,            // sweep.pause (at the end of the point)
  pause_now,        // sweep.pause {now: true}: outputs off at once, the point redone
  resume,           // sweep.resume
  suspend,          // a suspender's condition holds
  suspend_cleared,  // the condition has cleared for the stated time
  abort,            // sweep.abort, SIGINT/SIGTERM
  finish,           // the sweep has ended (complete, aborted or failed) and is closing its run
  ended,            // the run is closed, the rig is off
  trip,             // an interlock or a persistent instrument failure: latched
  reset,            // rig.reset by an operator
};

// What the shell must do for a transition; a bit set.
enum class RigAction : std::uint8_t {
  none = 0,
  safe_off = 1,         // shaker off, motor off, now
  interrupt_point = 2,  // end the current point at once; it is discarded and redone
  abort_run = 4,        // end the run
};

constexpr RigAction operator|(RigAction a, RigAction b) {
  return static_cast<RigAction>(static_cast<std::uint8_t>(a) | static_cast<std::uint8_t>(b));
}
constexpr bool has(RigAction set, RigAction a) {
  return (static_cast<std::uint8_t>(set) & static_cast<std::uint8_t>(a)) != 0;
}

std::string_view to_string(RigState s);
std::string_view to_string(RigEvent e);
std::optional<RigState> rig_state_from_string(std::string_view s);

struct RigTransition {
  RigState from = RigState::idle;
  RigState to = RigState::idle;
  RigAction actions = RigAction::none;
  std::string reason;  // why: the event's reason as given, e.g. "interlock motor_current: 1.3 A > 1 A"
};

// The outcome of offering an event: a transition, or why the event is refused in this state.
struct RigDecision {
  std::optional<RigTransition> transition;
  std::string refusal;  // set when transition is empty
};

class RigStateMachine {
 public:
  // Offers an event; on acceptance the state changes. A trip latches its reason as the fault.
  RigDecision offer(RigEvent event, const std::string& reason);

  [[nodiscard]] RigState state() const { return state_; }
  [[nodiscard]] const std::string& reason() const { return reason_; }
  // The latched fault's reason while faulted (kept through the run's close), else empty.
  [[nodiscard]] const std::string& fault() const { return fault_; }

 private:
  RigState state_ = RigState::idle;
  std::string reason_ = "daemon started";
  std::string fault_;
};

}  // namespace rheovane::daemon
