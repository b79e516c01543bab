#include "rheovane/daemon/supervisor.hpp"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {
namespace {

namespace code = jsonrpc::code;

double steady_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

json optional_json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json check_json(const InterlockCheck& c) {
  return {{"name", std::string(to_string(c.id))}, {"judged", c.judged},     {"tripped", c.tripped},
          {"value", optional_json(c.value)},      {"threshold", c.threshold}, {"unit", c.unit},
          {"detail", c.detail}};
}

}  // namespace

SupervisorOptions supervisor_options(const DaemonConfig& config) {
  SupervisorOptions o;
  o.limits = config.interlocks;
  o.limits.max_acceleration_m_s2 = config.limits.max_acceleration_m_s2;
  o.limits.max_motor_current_a = config.limits.max_motor_current_a;
  o.period = std::chrono::milliseconds(static_cast<int>(std::max(1.0, 1000.0 / config.supervisor_rate_hz)));
  return o;
}

Supervisor::Supervisor(hal::Rig& rig, SweepEngine& engine, Notify notify, SupervisorOptions options, LiveSource live)
    : rig_(rig), description_(rig.description()), engine_(engine), notify_(std::move(notify)), options_(options),
      live_(std::move(live)), suspender_(options.limits.suspend_clear_s) {
  const Stamp now = stamp();
  cache_.shaker_answered = cache_.motor_answered = now;
  live_changed_ = now;
  engine_.set_supervision(this);
}

Supervisor::~Supervisor() {
  stop();
  // The sweep thread calls back into this object: it must be gone first.
  engine_.abort("daemon");
  engine_.join();
  engine_.set_supervision(nullptr);
}

void Supervisor::shutdown(const std::string& why) {
  offer(RigEvent::abort, why);
  engine_.abort("daemon");
  engine_.join();
  stop();
}

void Supervisor::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  poll_readbacks();  // rig.status has readbacks from the first request on
  thread_ = std::thread([this] { main_loop(); });
}

void Supervisor::stop() {
  {
    std::lock_guard lock(wake_mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

Supervisor::Stamp Supervisor::stamp() const { return {steady_s(), rig_.clock().now_s()}; }

// An age is the shorter of wall time and rig time since the stamp: in emulation a model slower
// than real time (DEM) must not make an instrument look silent, nor one faster (pace = 0) make
// the readback poll look slow. On hardware the two clocks are the same.
double Supervisor::age_s(const Stamp& since) const {
  const Stamp now = stamp();
  return std::min(now.wall_s - since.wall_s, now.rig_s - since.rig_s);
}

void Supervisor::main_loop() {
  auto next_poll = std::chrono::steady_clock::now();
  while (!stop_) {
    if (poll_requested_.exchange(false) || std::chrono::steady_clock::now() >= next_poll) {
      const auto t0 = std::chrono::steady_clock::now();
      poll_readbacks();
      // Slow instruments (SCPI replies of tens of ms) get at most a third of their time polled:
      // the sweep's own commands must not queue behind the readbacks.
      const auto took = std::chrono::steady_clock::now() - t0;
      next_poll = std::chrono::steady_clock::now() + std::max<std::chrono::steady_clock::duration>(options_.readback_period, 2 * took);
    }
    judge();
    std::unique_lock lock(wake_mutex_);
    wake_.wait_for(lock, options_.period,
                   [this] { return stop_.load() || safe_off_requested_.load() || poll_requested_.load(); });
    if (safe_off_requested_.exchange(false)) {
      lock.unlock();
      if (const hal::Outcome off = engine_.safe_off_now(); !off.ok()) spdlog::error("safe-off incomplete: {}", off.message);
    }
  }
}

void Supervisor::poll_readbacks() {
  std::unique_lock lock(engine_.instrument_mutex(), std::defer_lock);
  if (!lock.try_lock_for(options_.period)) return;  // the sweep is inside a command: next time
  hal::ShakerReadback sh;
  hal::MotorReadback mo;
  const hal::Outcome ss = rig_.shaker().readback(sh);
  const hal::Outcome ms = rig_.motor().measure(mo);
  const Setpoint setpoint = engine_.commanded_setpoint();
  lock.unlock();
  const Stamp now = stamp();
  std::lock_guard guard(mutex_);
  cache_.shaker_status = ss;
  cache_.motor_status = ms;
  if (ss.ok()) {
    cache_.shaker = sh;
    cache_.shaker_answered = now;
  }
  if (ms.ok()) {
    cache_.motor = mo;
    cache_.motor_answered = now;
  }
  cache_.setpoint = setpoint;
  cache_.polled = now.wall_s;
}

InterlockInputs Supervisor::gather_inputs() {
  std::optional<acq::LiveMonitor> live;
  if (live_) live = live_();
  const Stamp now = stamp();
  std::lock_guard lock(mutex_);
  // Live data has changed when some stream took a sample (the snapshot's own stamp moves with the clock).
  auto taken = [](const acq::LiveMonitor& m) { return m.streams[0].taken + m.streams[1].taken; };
  if (live && (!live_snapshot_ || taken(*live) != taken(*live_snapshot_))) live_changed_ = now;
  live_snapshot_ = live;
  InterlockInputs in;
  const RigState s = machine_.state();
  in.point_active = s == RigState::running || s == RigState::suspended;
  if (!in.point_active) {
    active_since_.reset();
  } else if (!active_since_) {
    active_since_ = now.rig_s;
  }
  in.active_since_s = active_since_;
  in.live = live;
  in.live_unchanged_s = age_s(live_changed_);
  in.setpoint = cache_.setpoint;
  in.shaker = cache_.shaker;
  in.motor = cache_.motor;
  in.shaker_silent_s = age_s(cache_.shaker_answered);
  in.motor_silent_s = age_s(cache_.motor_answered);
  return in;
}

void Supervisor::judge() {
  const InterlockInputs in = gather_inputs();
  std::vector<InterlockCheck> checks = evaluate_interlocks(in, options_.limits);
  const InterlockCheck* tripped = nullptr;
  for (const auto& c : checks) {
    if (c.tripped) {
      tripped = &c;
      break;
    }
  }
  RigState state;
  {
    std::lock_guard lock(mutex_);
    checks_ = checks;
    state = machine_.state();
  }
  // Latched already: only a shaker found running again is acted on (the readback poll paces it).
  if (tripped && (state != RigState::faulted || (tripped->id == InterlockId::generator_setpoint && in.shaker &&
                                                  in.shaker->output_on && cache_fresh_trip()))) {
    trip(*tripped);
    return;
  }
  if (state != RigState::running && state != RigState::suspended) {
    std::lock_guard lock(mutex_);
    suspender_.reset();
    return;
  }
  const std::optional<std::string> why = suspend_condition(in, options_.limits);
  std::optional<RigEvent> event;
  {
    std::lock_guard lock(mutex_);
    event = suspender_.update(why.has_value(), steady_s());
    if (why) suspend_reason_ = *why;
  }
  if (event == RigEvent::suspend) offer(*event, "suspended: " + *why);
  if (event == RigEvent::suspend_cleared) offer(*event, "resumed: the condition (" + suspend_reason_ + ") has cleared");
}

// A re-trip while faulted waits for a readback newer than the last safe-off.
bool Supervisor::cache_fresh_trip() {
  std::lock_guard lock(mutex_);
  if (cache_.polled <= last_safe_off_at_) return false;
  last_safe_off_at_ = cache_.polled;
  return true;
}

void Supervisor::trip(const InterlockCheck& check) {
  // The outputs first, on this thread: nothing below may delay them.
  const hal::Outcome off = engine_.safe_off_now();
  const std::string name(to_string(check.id));
  json fault = {{"interlock", name},        {"value", optional_json(check.value)}, {"threshold", check.threshold},
                {"unit", check.unit},       {"detail", check.detail},              {"at", utc_now_iso8601()},
                {"safe_off", off.ok() ? "done" : "incomplete: " + off.message}};
  const std::string reason = "interlock " + name + ": " + check.detail;
  std::optional<RigTransition> t;
  {
    std::lock_guard lock(mutex_);
    last_safe_off_at_ = cache_.polled;
    if (machine_.state() != RigState::faulted) last_trip_ = fault;
    t = offer_locked(RigEvent::trip, reason, nullptr);
  }
  spdlog::error("{}; shaker and motor {}", reason, off.ok() ? "off" : "NOT confirmed off: " + off.message);
  engine_.fault(fault);
  if (t) act(*t, false);
}

std::optional<RigTransition> Supervisor::offer_locked(RigEvent event, const std::string& reason, std::string* refusal) {
  RigDecision d = machine_.offer(event, reason);
  if (!d.transition && refusal) *refusal = d.refusal;
  return d.transition;
}

bool Supervisor::offer(RigEvent event, const std::string& reason) {
  std::optional<RigTransition> t;
  {
    std::lock_guard lock(mutex_);
    t = offer_locked(event, reason, nullptr);
  }
  if (t) act(*t, true);
  return t.has_value();
}

void Supervisor::act(const RigTransition& t, bool safe_off) {
  if (has(t.actions, RigAction::interrupt_point)) engine_.interrupt_point(t.reason);
  if (safe_off && has(t.actions, RigAction::safe_off)) {
    // Done by the supervisor thread within one period: the caller may be an RPC thread, which
    // must never wait on an instrument.
    safe_off_requested_ = true;
    wake_.notify_all();
  }
  if (t.from != t.to) spdlog::info("rig {} -> {}: {}", to_string(t.from), to_string(t.to), t.reason);
  if (notify_ && t.from != t.to) {
    notify_("rig.state", {{"state", std::string(to_string(t.to))},
                          {"previous", std::string(to_string(t.from))},
                          {"reason", t.reason},
                          {"at", utc_now_iso8601()}});
  }
}

std::string Supervisor::start_sweep(const SweepPlan& plan, const Requester& who) {
  std::string refusal;
  std::optional<RigTransition> t;
  bool faulted = false;
  {
    std::lock_guard lock(mutex_);
    faulted = machine_.state() == RigState::faulted;
    t = offer_locked(RigEvent::start, "sweep.start" + (who.principal.empty() ? "" : " by " + who.principal), &refusal);
  }
  if (!t) throw RigRefusal(faulted ? rig_state_error : code::busy, refusal);
  act(*t, true);
  const auto id = engine_.start(plan, who);
  if (!id) {
    offer(RigEvent::ended, "the previous run was still closing");
    throw RigRefusal(code::busy, "the previous sweep is still closing its run: try again in a moment");
  }
  return *id;
}

void Supervisor::abort(const std::string& by, const std::string& why) {
  std::string refusal;
  std::optional<RigTransition> t;
  {
    std::lock_guard lock(mutex_);
    t = offer_locked(RigEvent::abort, why + (by.empty() ? "" : " by " + by), &refusal);
  }
  if (!t) throw RigRefusal(code::not_running, refusal);
  engine_.abort(by);
  act(*t, true);
}

void Supervisor::pause(bool now, const std::string& by) {
  std::string refusal;
  std::optional<RigTransition> t;
  const std::string who = by.empty() ? "" : " by " + by;
  {
    std::lock_guard lock(mutex_);
    t = offer_locked(now ? RigEvent::pause_now : RigEvent::pause,
                     now ? "paused now" + who + ": outputs off, the point is redone on resume"
                         : "paused" + who + " at the end of the current point",
                     &refusal);
  }
  if (!t) throw RigRefusal(rig_state_error, refusal);
  act(*t, true);
}

void Supervisor::resume(const std::string& by) {
  std::string refusal;
  std::optional<RigTransition> t;
  {
    std::lock_guard lock(mutex_);
    t = offer_locked(RigEvent::resume, "resumed" + (by.empty() ? "" : " by " + by), &refusal);
    suspender_.reset();
  }
  if (!t) throw RigRefusal(rig_state_error, refusal);
  act(*t, true);
}

void Supervisor::reset(const std::string& by) {
  if (engine_.running()) {
    throw RigRefusal(rig_state_error, "the faulted run is still closing its file: wait a moment, then call rig.reset");
  }
  std::string refusal;
  std::optional<RigTransition> t;
  {
    std::lock_guard lock(mutex_);
    const std::string fault = machine_.fault();
    t = offer_locked(RigEvent::reset, "rig.reset" + (by.empty() ? "" : " by " + by) + " (fault was: " + fault + ")",
                     &refusal);
  }
  if (!t) throw RigRefusal(rig_state_error, refusal);
  act(*t, true);
}

RigState Supervisor::state() const {
  std::lock_guard lock(mutex_);
  return machine_.state();
}

void Supervisor::on_armed(const std::string& run_id) { offer(RigEvent::armed, "run " + run_id + " armed"); }

bool Supervisor::holding() const {
  const RigState s = state();
  return s == RigState::paused || s == RigState::suspended;
}

void Supervisor::on_finishing(const RunRecord& run) {
  offer(RigEvent::finish,
        "run " + run.id + " " + std::string(to_string(run.state)) + (run.message.empty() ? "" : ": " + run.message));
}

void Supervisor::on_outputs_off() {
  poll_requested_ = true;
  wake_.notify_all();
}

void Supervisor::on_ended(const RunRecord& run) {
  offer(RigEvent::ended, "run " + run.id + " closed (" + std::string(to_string(run.state)) + ")");
  // The run's safe-off has changed the outputs: show it in rig.status without waiting a period.
  poll_requested_ = true;
  wake_.notify_all();
}

json Supervisor::readbacks_json() const {
  auto status = [](const hal::Outcome& o) { return std::string(hal::to_string(o.status)); };
  json shaker = {{"name", rig_.shaker().name()},
                 {"endpoint", rig_.shaker().endpoint()},
                 {"status", status(cache_.shaker_status)},
                 {"message", cache_.shaker_status.message},
                 {"age_s", age_s(cache_.shaker_answered)}};
  if (cache_.shaker) {
    shaker["output_on"] = cache_.shaker->output_on;
    shaker["frequency_hz"] = cache_.shaker->frequency_hz;
    shaker["amplitude_mm"] = cache_.shaker->amplitude_m * 1e3;
  }
  json motor = {{"name", rig_.motor().name()},
                {"endpoint", rig_.motor().endpoint()},
                {"status", status(cache_.motor_status)},
                {"message", cache_.motor_status.message},
                {"age_s", age_s(cache_.motor_answered)}};
  if (cache_.motor) {
    motor["output_on"] = cache_.motor->output_on;
    motor["voltage_v"] = cache_.motor->voltage_v;
    motor["current_a"] = cache_.motor->current_a;
  }
  const Setpoint& sp = cache_.setpoint;
  return {{"shaker", shaker},
          {"motor", motor},
          {"setpoint",
           {{"shaker_on", sp.shaker_on},
            {"frequency_hz", sp.frequency_hz},
            {"amplitude_mm", sp.amplitude_m * 1e3},
            {"motor_on", sp.motor_on}}}};
}

json Supervisor::status() const {
  std::lock_guard lock(mutex_);
  json j = readbacks_json();
  j["description"] = description_;
  j["state"] = std::string(to_string(machine_.state()));
  j["reason"] = machine_.reason();
  j["fault"] = machine_.state() == RigState::faulted ? last_trip_ : json(nullptr);
  if (machine_.state() == RigState::faulted && last_trip_.is_null()) j["fault"] = {{"detail", machine_.fault()}};
  j["ages_on"] = rig_.clock().is_simulated() ? "rig clock (simulated)" : "monotonic clock";
  j["clock"] = {{"now_s", rig_.clock().now_s()}, {"simulated", rig_.clock().is_simulated()}};
  json checks = json::array();
  for (const auto& c : checks_) checks.push_back(check_json(c));
  j["interlocks"] = std::move(checks);
  j["live"] = live_snapshot_ ? json{{"updated_at_s", live_snapshot_->updated_at_s},
                                    {"plate_acceleration_m_s2", optional_json(live_snapshot_->plate_acceleration_m_s2)},
                                    {"omega_rad_s", optional_json(live_snapshot_->omega_rad_s)}}
                             : json(nullptr);
  j["encoder"] = {{"name", rig_.angle().name()},
                  {"endpoint", rig_.angle().endpoint()},
                  {"rate_hz", rig_.angle().nominal_rate_hz()},
                  {"resolution_rad", rig_.angle().resolution_rad()}};
  j["laser"] = {{"name", rig_.displacement().name()},
                {"endpoint", rig_.displacement().endpoint()},
                {"rate_hz", rig_.displacement().nominal_rate_hz()},
                {"resolution_m", rig_.displacement().resolution_m()}};
  j["sweep_running"] = engine_.running();
  return j;
}

}  // namespace rheovane::daemon
