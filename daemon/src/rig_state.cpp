#include "rheovane/daemon/rig_state.hpp"

#include <array>
#include <initializer_list>

namespace rheovane::daemon {
namespace {

using S = RigState;
using E = RigEvent;
using A = RigAction;

constexpr std::uint8_t bit(S s) { return static_cast<std::uint8_t>(1u << static_cast<unsigned>(s)); }
constexpr std::uint8_t states(std::initializer_list<S> list) {
  std::uint8_t m = 0;
  for (S s : list) m = static_cast<std::uint8_t>(m | bit(s));
  return m;
}

// One row per allowed (states, event): the state it leads to and what the shell must do.
struct Row {
  std::uint8_t from;
  E event;
  S to;
  A actions;
};

constexpr std::uint8_t in_run = states({S::arming, S::running, S::paused, S::suspended});
constexpr std::uint8_t not_faulted = static_cast<std::uint8_t>(in_run | states({S::idle, S::finishing}));

constexpr std::array kTable = {
    Row{states({S::idle}), E::start, S::arming, A::none},
    Row{states({S::arming}), E::armed, S::running, A::none},
    // The engine could not take the run (it was still closing the previous one).
    Row{states({S::arming}), E::ended, S::idle, A::none},
    Row{states({S::running, S::suspended}), E::pause, S::paused, A::none},
    // A suspended point is already off and discarded; pausing it keeps it so once cleared.
    Row{states({S::running, S::suspended}), E::pause_now, S::paused, A::safe_off | A::interrupt_point},
    Row{states({S::paused}), E::resume, S::running, A::none},
    Row{states({S::running}), E::suspend, S::suspended, A::safe_off | A::interrupt_point},
    Row{states({S::suspended}), E::suspend_cleared, S::running, A::none},
    Row{in_run, E::abort, S::finishing, A::abort_run},
    Row{in_run, E::finish, S::finishing, A::none},
    Row{states({S::finishing}), E::ended, S::idle, A::none},
    Row{not_faulted, E::trip, S::faulted, A::safe_off | A::abort_run},
    // Faulted is latched: the run still closes, a second trip keeps the outputs off, only a reset leaves.
    Row{states({S::faulted}), E::trip, S::faulted, A::safe_off},
    Row{states({S::faulted}), E::abort, S::faulted, A::abort_run},
    Row{states({S::faulted}), E::finish, S::faulted, A::none},
    Row{states({S::faulted}), E::ended, S::faulted, A::none},
    Row{states({S::faulted}), E::reset, S::idle, A::none},
};

std::string refusal_for(E e, S s, const std::string& fault) {
  const std::string in = std::string(to_string(s));
  if (s == S::faulted && e != E::reset) {
    return "the rig is faulted (" + fault + "): check the rig, then call rig.reset before the next run";
  }
  switch (e) {
    case E::start: return "a sweep is already " + in + ": wait for it or call sweep.abort";
    case E::pause:
    case E::pause_now:
      return s == S::paused ? "the sweep is already paused: call sweep.resume" : "no sweep is running to pause (rig " + in + ")";
    case E::resume: return "the sweep is not paused (rig " + in + "): nothing to resume";
    case E::reset: return "nothing to reset: the rig is not faulted (rig " + in + ")";
    case E::abort: return "no sweep is running (rig " + in + ")";
    default: return "event " + std::string(to_string(e)) + " does not apply while the rig is " + in;
  }
}

}  // namespace

std::string_view to_string(RigState s) {
  switch (s) {
    case S::idle: return "idle";
    case S::arming: return "arming";
    case S::running: return "running";
    case S::paused: return "paused";
    case S::suspended: return "suspended";
    case S::finishing: return "finishing";
    case S::faulted: return "faulted";
  }
  return "unknown";
}

std::string_view to_string(RigEvent e) {
  switch (e) {
    case E::start: return "start";
    case E::armed: return "armed";
    case E::pause: return "pause";
    case E::pause_now: return "pause_now";
    case E::resume: return "resume";
    case E::suspend: return "suspend";
    case E::suspend_cleared: return "suspend_cleared";
    case E::abort: return "abort";
    case E::finish: return "finish";
    case E::ended: return "ended";
    case E::trip: return "trip";
    case E::reset: return "reset";
  }
  return "unknown";
}

std::optional<RigState> rig_state_from_string(std::string_view s) {
  for (S x : {S::idle, S::arming, S::running, S::paused, S::suspended, S::finishing, S::faulted}) {
    if (to_string(x) == s) return x;
  }
  return std::nullopt;
}

RigDecision RigStateMachine::offer(RigEvent event, const std::string& reason) {
  for (const Row& row : kTable) {
    if (row.event != event || (row.from & bit(state_)) == 0) continue;
    RigTransition t{state_, row.to, row.actions, reason};
    if (event == E::trip && state_ != S::faulted) fault_ = reason;
    if (event == E::reset) fault_.clear();
    // A latched fault stays the reason shown until reset; later events only add to the log.
    if (!(state_ == S::faulted && row.to == S::faulted)) reason_ = reason;
    state_ = row.to;
    return {t, {}};
  }
  return {std::nullopt, refusal_for(event, state_, fault_)};
}

}  // namespace rheovane::daemon
