// The supervisor's pure core: the state machine's table, the interlocks' verdicts and the
// suspender's timing, fed synthetic events and snapshots.
#include <gtest/gtest.h>

#include "rheovane/daemon/interlocks.hpp"
#include "rheovane/daemon/rig_state.hpp"

using namespace rheovane;
using namespace rheovane::daemon;

namespace {

RigTransition accept(RigStateMachine& m, RigEvent e, const std::string& why = "test") {
  RigDecision d = m.offer(e, why);
  EXPECT_TRUE(d.transition) << to_string(e) << " refused in " << to_string(m.state()) << ": " << d.refusal;
  return d.transition.value_or(RigTransition{});
}

InterlockInputs quiet_inputs() {
  InterlockInputs in;
  in.point_active = true;
  acq::LiveMonitor m;
  m.updated_at_s = 10.0;
  for (auto& s : m.streams) {
    s.newest_sample_s = 10.0;
    s.newest_valid_s = 10.0;
    s.drained_to_s = 10.0;
  }
  in.active_since_s = 0.0;
  m.drive_frequency_hz = 100.0;
  m.drive_amplitude_m = 0.026e-3;
  m.plate_acceleration_m_s2 = 10.3;
  m.omega_rad_s = 0.1;
  in.live = m;
  in.setpoint = {true, 100.0, 0.026e-3, true, true};
  in.shaker = hal::ShakerReadback{100.0, 0.026e-3, true};
  in.motor = hal::MotorReadback{3.0, 0.15, true};
  return in;
}

// By value: the callers pass evaluate_interlocks' temporary.
InterlockCheck check(const std::vector<InterlockCheck>& v, InterlockId id) { return v.at(static_cast<std::size_t>(id)); }

}  // namespace

TEST(RigStateMachine, ARunGoesIdleArmingRunningFinishingIdle) {
  RigStateMachine m;
  EXPECT_EQ(m.state(), RigState::idle);
  EXPECT_EQ(accept(m, RigEvent::start).to, RigState::arming);
  EXPECT_EQ(accept(m, RigEvent::armed).to, RigState::running);
  EXPECT_EQ(accept(m, RigEvent::finish).to, RigState::finishing);
  const RigTransition t = accept(m, RigEvent::ended, "run 7 closed");
  EXPECT_EQ(t.from, RigState::finishing);
  EXPECT_EQ(t.to, RigState::idle);
  EXPECT_EQ(m.reason(), "run 7 closed");
}

TEST(RigStateMachine, PauseNowSwitchesOffAndInterruptsPauseAtEndOfPointDoesNot) {
  RigStateMachine m;
  accept(m, RigEvent::start);
  accept(m, RigEvent::armed);
  const RigTransition later = accept(m, RigEvent::pause);
  EXPECT_EQ(later.to, RigState::paused);
  EXPECT_EQ(later.actions, RigAction::none);
  EXPECT_FALSE(m.offer(RigEvent::pause_now, "again").transition) << "already paused";
  accept(m, RigEvent::resume);
  const RigTransition now = accept(m, RigEvent::pause_now);
  EXPECT_TRUE(has(now.actions, RigAction::safe_off));
  EXPECT_TRUE(has(now.actions, RigAction::interrupt_point));
  EXPECT_EQ(accept(m, RigEvent::resume).to, RigState::running);
  const RigDecision again = m.offer(RigEvent::resume, "twice");
  ASSERT_FALSE(again.transition);
  EXPECT_NE(again.refusal.find("not paused"), std::string::npos) << again.refusal;
}

TEST(RigStateMachine, SuspenderSuspendsAndClearsBackToRunning) {
  RigStateMachine m;
  accept(m, RigEvent::start);
  accept(m, RigEvent::armed);
  const RigTransition s = accept(m, RigEvent::suspend, "laser out of range");
  EXPECT_EQ(s.to, RigState::suspended);
  EXPECT_TRUE(has(s.actions, RigAction::interrupt_point));
  EXPECT_EQ(accept(m, RigEvent::suspend_cleared).to, RigState::running);
  EXPECT_FALSE(m.offer(RigEvent::suspend_cleared, "twice").transition);
}

TEST(RigStateMachine, ATripLatchesUntilResetAndStartNamesTheFaultAndRigReset) {
  RigStateMachine m;
  accept(m, RigEvent::start);
  accept(m, RigEvent::armed);
  const RigTransition t = accept(m, RigEvent::trip, "interlock motor_current: 1.3 A > 1 A");
  EXPECT_EQ(t.to, RigState::faulted);
  EXPECT_TRUE(has(t.actions, RigAction::safe_off));
  EXPECT_TRUE(has(t.actions, RigAction::abort_run));
  // The run closes; the fault stays, and so does its reason.
  accept(m, RigEvent::finish, "run failed");
  accept(m, RigEvent::ended, "run closed");
  EXPECT_EQ(m.state(), RigState::faulted);
  EXPECT_EQ(m.reason(), "interlock motor_current: 1.3 A > 1 A");
  const RigDecision start = m.offer(RigEvent::start, "sweep.start");
  ASSERT_FALSE(start.transition);
  EXPECT_NE(start.refusal.find("motor_current"), std::string::npos) << start.refusal;
  EXPECT_NE(start.refusal.find("rig.reset"), std::string::npos) << start.refusal;
  // A second trip keeps the outputs off but not the first fault's place.
  EXPECT_TRUE(has(accept(m, RigEvent::trip, "another").actions, RigAction::safe_off));
  EXPECT_EQ(m.fault(), "interlock motor_current: 1.3 A > 1 A");
  EXPECT_EQ(accept(m, RigEvent::reset, "rig.reset").to, RigState::idle);
  EXPECT_TRUE(m.fault().empty());
  EXPECT_TRUE(m.offer(RigEvent::start, "sweep.start").transition);
}

TEST(RigStateMachine, RefusalsSayWhatToCallInstead) {
  RigStateMachine m;
  EXPECT_NE(m.offer(RigEvent::reset, "x").refusal.find("not faulted"), std::string::npos);
  EXPECT_NE(m.offer(RigEvent::pause, "x").refusal.find("no sweep is running"), std::string::npos);
  EXPECT_NE(m.offer(RigEvent::abort, "x").refusal.find("no sweep is running"), std::string::npos);
  accept(m, RigEvent::start);
  EXPECT_NE(m.offer(RigEvent::start, "x").refusal.find("sweep.abort"), std::string::npos);
  EXPECT_EQ(rig_state_from_string("suspended"), RigState::suspended);
  EXPECT_FALSE(rig_state_from_string("exploded"));
}

TEST(Interlocks, AQuietRigTripsNothingAndEveryCheckIsJudged) {
  const auto checks = evaluate_interlocks(quiet_inputs(), {});
  ASSERT_EQ(checks.size(), interlock_count);
  for (const auto& c : checks) {
    EXPECT_TRUE(c.judged) << to_string(c.id);
    EXPECT_FALSE(c.tripped) << to_string(c.id) << ": " << c.detail;
  }
}

TEST(Interlocks, EachTripsOnItsOwnConditionWithItsValues) {
  InterlockLimits l;
  {
    InterlockInputs in = quiet_inputs();
    in.live->plate_acceleration_m_s2 = 1400.0;
    const InterlockCheck c = check(evaluate_interlocks(in, l), InterlockId::plate_acceleration);
    EXPECT_TRUE(c.tripped);
    EXPECT_DOUBLE_EQ(*c.value, 1400.0);
    EXPECT_NE(c.detail.find("1400"), std::string::npos) << c.detail;
  }
  {
    InterlockInputs in = quiet_inputs();
    in.live->plate_acceleration_m_s2 = 1250.0;  // above the plan's limit, inside the noise margin
    EXPECT_FALSE(check(evaluate_interlocks(in, l), InterlockId::plate_acceleration).tripped);
  }
  {
    InterlockInputs in = quiet_inputs();
    in.live->omega_rad_s = 7.0;
    EXPECT_TRUE(check(evaluate_interlocks(in, l), InterlockId::vane_overspeed).tripped);
  }
  {
    InterlockInputs in = quiet_inputs();
    in.motor->current_a = 1.2;
    const InterlockCheck c = check(evaluate_interlocks(in, l), InterlockId::motor_current);
    EXPECT_TRUE(c.tripped);
    EXPECT_NE(c.detail.find("1.2 A"), std::string::npos) << c.detail;
  }
  {
    InterlockInputs in = quiet_inputs();
    in.shaker->frequency_hz = 103.0;  // 3 % off
    EXPECT_TRUE(check(evaluate_interlocks(in, l), InterlockId::generator_setpoint).tripped);
    in.shaker->frequency_hz = 101.0;
    EXPECT_FALSE(check(evaluate_interlocks(in, l), InterlockId::generator_setpoint).tripped);
    in.setpoint.settled = false;  // a command failed: its outcome is unknown, not held against it
    in.shaker->frequency_hz = 150.0;
    EXPECT_FALSE(check(evaluate_interlocks(in, l), InterlockId::generator_setpoint).judged);
  }
  {
    InterlockInputs in = quiet_inputs();
    in.setpoint.shaker_on = false;  // idle, yet the generator drives
    const InterlockCheck c = check(evaluate_interlocks(in, l), InterlockId::generator_setpoint);
    EXPECT_TRUE(c.tripped);
    EXPECT_NE(c.detail.find("ON"), std::string::npos) << c.detail;
  }
  {
    InterlockInputs in = quiet_inputs();
    in.live->streams[1].newest_sample_s = 8.5;  // the laser's reader found nothing new for 1.5 s
    in.live->streams[1].newest_valid_s = 8.5;
    EXPECT_TRUE(check(evaluate_interlocks(in, l), InterlockId::dz_silent).tripped);
    EXPECT_FALSE(check(evaluate_interlocks(in, l), InterlockId::theta_silent).tripped);
  }
  {
    InterlockInputs in = quiet_inputs();
    in.active_since_s = 8.0;
    in.live->streams[1].newest_sample_s.reset();  // not one laser sample since the run went live
    in.live->streams[1].newest_valid_s.reset();
    const InterlockCheck c = check(evaluate_interlocks(in, l), InterlockId::dz_silent);
    EXPECT_TRUE(c.tripped);
    EXPECT_NEAR(c.value.value_or(0.0), 2.0, 1e-9) << "silent since the run went live, not since t = 0";
  }
  {
    InterlockInputs in = quiet_inputs();
    in.live->streams[0].newest_valid_s = 8.8;  // encoder samples arrive, all invalid for 1.2 s
    EXPECT_TRUE(check(evaluate_interlocks(in, l), InterlockId::theta_silent).tripped);
  }
  {
    InterlockInputs in = quiet_inputs();
    in.live_unchanged_s = 2.5;
    EXPECT_TRUE(check(evaluate_interlocks(in, l), InterlockId::live_data_stalled).tripped);
  }
  {
    InterlockInputs in = quiet_inputs();
    in.shaker_silent_s = 1.5;
    in.motor_silent_s = 0.5;
    const auto checks = evaluate_interlocks(in, l);
    EXPECT_TRUE(check(checks, InterlockId::shaker_not_answering).tripped);
    EXPECT_FALSE(check(checks, InterlockId::motor_not_answering).tripped);
  }
}

// CI found it (e2e_emulated_sweep, pace = 0, a loaded 2-core host): the encoder's reader had taken
// 1.51 s of samples while the laser's reader had not run yet, and the laser was judged silent
// against the encoder's stamps. A reader that lags is not a silent sensor.
TEST(Interlocks, AReaderLaggingBehindTheOtherStreamIsNotASilentSensor) {
  InterlockLimits l;
  InterlockInputs in = quiet_inputs();
  in.live->streams[0].newest_sample_s = 1.51;
  in.live->streams[0].drained_to_s = 1.51;
  in.live->streams[1] = {};  // the laser's reader has not drained yet: nothing known
  EXPECT_FALSE(check(evaluate_interlocks(in, l), InterlockId::dz_silent).tripped);
  EXPECT_FALSE(check(evaluate_interlocks(in, l), InterlockId::dz_silent).judged);
  in.live->streams[1].newest_sample_s = 0.2;  // it drained up to 0.21 s only: 10 ms behind its own mark
  in.live->streams[1].newest_valid_s = 0.2;
  in.live->streams[1].drained_to_s = 0.21;
  const InterlockCheck c = check(evaluate_interlocks(in, l), InterlockId::dz_silent);
  EXPECT_TRUE(c.judged);
  EXPECT_FALSE(c.tripped) << c.detail;
  EXPECT_FALSE(suspend_condition(in, l));
}

TEST(Interlocks, LiveChecksWaitForARunAndForData) {
  InterlockInputs in = quiet_inputs();
  in.point_active = false;
  in.live->plate_acceleration_m_s2 = 5000.0;
  in.live->streams[1].newest_sample_s = 0.0;
  auto checks = evaluate_interlocks(in, {});
  EXPECT_FALSE(check(checks, InterlockId::plate_acceleration).judged);
  EXPECT_FALSE(check(checks, InterlockId::dz_silent).judged);
  EXPECT_TRUE(check(checks, InterlockId::motor_current).judged) << "readbacks are judged in every state";
  in.point_active = true;
  in.live.reset();
  checks = evaluate_interlocks(in, {});
  EXPECT_FALSE(check(checks, InterlockId::plate_acceleration).judged);
  EXPECT_FALSE(check(checks, InterlockId::vane_overspeed).judged);
}

TEST(Suspenders, OutOfRangeAndReconnectingSuspendShortOfTheInterlocks) {
  InterlockLimits l;
  InterlockInputs in = quiet_inputs();
  EXPECT_FALSE(suspend_condition(in, l));
  in.live->streams[1].newest_valid_s = 9.7;  // 0.3 s of invalid laser samples
  auto why = suspend_condition(in, l);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("laser"), std::string::npos) << *why;
  EXPECT_FALSE(check(evaluate_interlocks(in, l), InterlockId::dz_silent).tripped) << "suspend first, trip later";
  in = quiet_inputs();
  in.motor_silent_s = 0.3;
  why = suspend_condition(in, l);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("reconnecting"), std::string::npos) << *why;
}

TEST(Suspenders, TheTimerResumesOnlyAfterTheConditionStayedClear) {
  SuspenderTimer t(1.0);
  EXPECT_FALSE(t.update(false, 0.0));
  EXPECT_EQ(t.update(true, 0.1), RigEvent::suspend);
  EXPECT_FALSE(t.update(true, 0.2));
  EXPECT_FALSE(t.update(false, 0.3));
  EXPECT_FALSE(t.update(true, 0.9)) << "came back: the clear time starts again";
  EXPECT_FALSE(t.update(false, 1.0));
  EXPECT_FALSE(t.update(false, 1.9));
  EXPECT_EQ(t.update(false, 2.0), RigEvent::suspend_cleared);
  EXPECT_FALSE(t.suspended());
}
