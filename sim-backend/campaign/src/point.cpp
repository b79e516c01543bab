#include "rheovane/campaign/point.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <numbers>

#include <toml++/toml.h>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/campaign/transient.hpp"
#include "rheovane/dem/refusal.hpp"
#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/scene_values.hpp"

namespace rheovane::campaign {
namespace {

void assign(toml::table& t, const std::string& key, const Value& value) {
  toml::table* cur = &t;
  std::size_t start = 0;
  for (std::size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', start)) {
    const std::string part = key.substr(start, dot - start);
    if (!cur->contains(part)) cur->insert(part, toml::table{});
    toml::table* next = cur->get_as<toml::table>(part);
    if (!next) throw SpecError(fmt::format("key '{}': '{}' is a value in the scene, not a table", key, part));
    cur = next;
    start = dot + 1;
  }
  const std::string leaf = key.substr(start);
  std::visit([&](const auto& v) { cur->insert_or_assign(leaf, v); }, value);
}

// The scene's table with [set], the point's values and its seed; the observables a point needs
// added to what the scene records. Returns f/f1 when the point gives the frequency that way.
std::optional<double> point_table(const CampaignSpec& spec, const Point& point, toml::table& t) {
  t = toml::parse(spec.scene_text, spec.scene_path.string());
  std::optional<double> f_over_f1;
  auto apply = [&](const Assignment& a) {
    if (a.key != kFOverF1) return assign(t, a.key, a.value);
    const auto* d = std::get_if<double>(&a.value);
    const auto* i = std::get_if<std::int64_t>(&a.value);
    if (!d && !i) throw SpecError(fmt::format("key '{}': expects a number", kFOverF1));
    f_over_f1 = d ? *d : static_cast<double>(*i);
    if (!(*f_over_f1 > 0.0)) throw SpecError(fmt::format("key '{}': {} is not > 0", kFOverF1, *f_over_f1));
  };
  for (const Assignment& a : spec.set) apply(a);
  for (const Assignment& a : point.values) apply(a);
  if (point.seed_given) assign(t, "scene.seed", point.seed);
  const bool rig = dem::scene_string(t, "dem.geometry", "seed_box") == "rig";
  toml::array* record = t["observables"]["record"].as_array();
  if (record) {
    for (const char* need : {rig ? "vane" : "probe", "coordination", "energies", "dissipation"}) {
      bool have = false;
      for (const toml::node& n : *record) have = have || n.value<std::string>() == need;
      if (!have) record->push_back(need);
    }
  }
  return f_over_f1;
}

dem::DemScene build(const CampaignSpec& spec, const Point& point) {
  toml::table t;
  const std::optional<double> f_over_f1 = point_table(spec, point, t);
  dem::SceneKeyRecorder keys;
  const auto seed = static_cast<std::uint64_t>(dem::scene_value(t, "scene.seed", 1, 0, 9e15));
  dem::DemScene scene = dem::build_dem_scene(t, seed, 1);  // one thread: a point's bits depend on nothing else
  keys.accept("rig.torque_at_3v_nm");
  keys.refuse_unread(t, dem::kDemSceneTables);
  if (f_over_f1) {
    const double g = std::abs(scene.system->config().gravity.z);
    if (!(scene.drive_amplitude > 0.0 && g > 0.0)) {
      throw SpecError(fmt::format("key '{}': f1 = sqrt(g/A)/2pi needs gravity on and a drive amplitude > 0", kFOverF1));
    }
    scene.drive_frequency = *f_over_f1 * std::sqrt(g / scene.drive_amplitude) / (2.0 * std::numbers::pi);
  }
  return scene;
}

// The observable's estimate from the samples after the cut (times in t0).
struct Estimate {
  bool cut_found = false;
  double t_cut = 0.0;
  analysis::OmegaEstimate w;
};

Estimate estimate(const dem::Recorder& rec, const char* position, double t_drive, const TransientRule& rule, double scale,
                  bool final) {
  Estimate e;
  const dem::Column* t = rec.find("time");
  const dem::Column* x = rec.find(position);
  if (!t || !x || t->values.size() < 3) return e;
  const std::vector<double> rates = block_rates(t->values, x->values, t_drive, rule.block / scale);
  const std::optional<std::size_t> cut = mser_cut(rates, static_cast<std::size_t>(rule.batch));
  e.cut_found = cut.has_value();
  if (!cut && !final) return e;
  e.t_cut = cut ? t_drive + static_cast<double>(*cut) * rule.block / scale : 0.5 * (t_drive + t->values.back());
  analysis::Series s;
  for (std::size_t i = 0; i < t->values.size(); ++i) {
    if (t->values[i] < e.t_cut) continue;
    s.t.push_back(t->values[i]);
    s.v.push_back(x->values[i]);
  }
  e.w = analysis::estimate_omega(s);
  return e;
}

double mean_from(const dem::Recorder& rec, const char* name, std::size_t i0) {
  const dem::Column* c = rec.find(name);
  if (!c || i0 >= c->values.size()) return PointResult::nan;
  double sum = 0.0;
  for (std::size_t i = i0; i < c->values.size(); ++i) sum += c->values[i];
  return sum / static_cast<double>(c->values.size() - i0);
}

double rate_from(const dem::Recorder& rec, const char* name, std::size_t i0) {
  const dem::Column* c = rec.find(name);
  const dem::Column* t = rec.find("time");
  if (!c || !t || i0 + 1 >= c->values.size()) return PointResult::nan;
  return (c->values.back() - c->values[i0]) / (t->values.back() - t->values[i0]);
}

// The averaged window's means: dissipation rates, coordination, the rotational share.
void window_means(const dem::Recorder& rec, double t_cut, PointResult& r) {
  const dem::Column* t = rec.find("time");
  std::size_t i0 = 0;
  while (t && i0 < t->values.size() && t->values[i0] < t_cut) ++i0;
  r.injected_rate = rate_from(rec, "injected", i0);
  r.bottom_rate = rate_from(rec, "dissipated_bottom", i0);
  r.bulk_rate = rate_from(rec, "dissipated_bulk", i0);
  r.bottom_share = r.bottom_rate / (r.bottom_rate + r.bulk_rate);
  r.coordination = mean_from(rec, "coordination", i0);
  r.erot_over_etra = mean_from(rec, "e_rot_per_grain", i0) / mean_from(rec, "e_tra_per_grain", i0);
}

void fill_result(const Estimate& e, const dem::Recorder& rec, double t_drive, double t_now, double scale, PointResult& r) {
  r.transient_found = e.cut_found;
  r.transient = (e.t_cut - t_drive) * scale;
  r.t_driven = (t_now - t_drive) * scale;
  r.t_averaged = (t_now - e.t_cut) * scale;
  if (e.w.ok) {
    r.value = e.w.omega_rad_s / scale;  // d/t0, or rad/s on the rig
    r.stderr_ = e.w.stderr_rad_s / scale;
    r.stderr_converged = e.w.stderr_converged;
  }
  window_means(rec, e.t_cut, r);
}

bool met_target(const Estimate& e, const StopRule& stop, double t_now, double scale) {
  return stop.target_se > 0.0 && e.cut_found && e.w.ok && e.w.stderr_converged && e.w.stderr_rad_s / scale < stop.target_se &&
         (t_now - e.t_cut) * scale >= stop.min_time;
}

// Drives the settled scene sample by sample until the target or the time cap; returns the estimate.
Estimate drive(dem::DemScene& scene, dem::Recorder& rec, const CampaignSpec& spec, double scale, const char* position,
               const std::function<void()>& between, PointResult& r) {
  dem::System& sys = *scene.system;
  const double dt = sys.config().dt;
  const double t_drive = sys.time();
  const double t_end = t_drive + spec.stop.time / scale;
  const double check_every = (spec.stop.check_every > 0.0 ? spec.stop.check_every : 10.0 * spec.transient.block) / scale;
  const auto sample_steps = std::max<std::int64_t>(1, std::llround(scene.sample_every / dt));
  double next_check = t_drive + check_every;
  while (true) {
    const std::int64_t left = std::llround((t_end - sys.time()) / dt);
    if (left <= 0) break;
    sys.run(static_cast<std::uint64_t>(std::min(sample_steps, left)));
    rec.sample(scene);
    if (between) between();
    if (sys.time() + 0.5 * dt < next_check) continue;
    next_check += check_every;
    const Estimate e = estimate(rec, position, t_drive, spec.transient, scale, false);
    if (met_target(e, spec.stop, sys.time(), scale)) {
      r.stop = StopReason::target_se;
      return e;
    }
  }
  r.stop = StopReason::time;
  return estimate(rec, position, t_drive, spec.transient, scale, true);
}

}  // namespace

std::string_view to_string(StopReason r) {
  switch (r) {
    case StopReason::target_se: return "target_se";
    case StopReason::time: return "time";
    case StopReason::refused: return "refused";
  }
  return "time";
}

std::optional<StopReason> stop_reason_from(std::string_view s) {
  for (StopReason r : {StopReason::target_se, StopReason::time, StopReason::refused}) {
    if (to_string(r) == s) return r;
  }
  return std::nullopt;
}

void check_point(const CampaignSpec& spec, const Point& point) {
  try {
    (void)build(spec, point);
  } catch (const SpecError& e) {
    throw SpecError(fmt::format("{}: point {} ({}): {}", spec.spec_path.string(), point.index, point.label(), e.what()));
  } catch (const std::exception& e) {
    throw SpecError(fmt::format("{}: point {} ({}): the scene refuses it: {}", spec.spec_path.string(), point.index,
                                point.label(), e.what()));
  }
}

PointRun run_point(const CampaignSpec& spec, const Point& point, const std::function<void()>& between_samples) {
  const auto wall0 = std::chrono::steady_clock::now();
  PointRun run;
  dem::DemScene scene = build(spec, point);
  PointResult& r = run.result;
  r.geometry = scene.geometry;
  const bool rig = scene.geometry == "rig";
  const double scale = rig ? scene.units.t0_s : 1.0;  // spec times are seconds for the rig
  r.observable = rig ? "omega" : "v";
  r.time_unit = rig ? "s" : "t0";
  r.amplitude = rig ? scene.units.length_to_si(scene.drive_amplitude) : scene.drive_amplitude;
  r.frequency = scene.drive_frequency / scale;
  const double g = std::abs(scene.system->config().gravity.z);
  r.f1 = scene.drive_amplitude > 0.0 ? std::sqrt(g / scene.drive_amplitude) / (2.0 * std::numbers::pi) / scale : PointResult::nan;
  run.notes = scene.notes;
  run.notes.push_back("campaign point " + std::to_string(point.index) + ": " + point.label());
  try {
    dem::settle_and_start_drive(scene);
    run.series.emplace(scene);
    run.series->sample(scene);
    const double t_drive = scene.system->time();
    const char* position = rig ? "vane_theta" : "probe_x";
    const Estimate e = drive(scene, *run.series, spec, scale, position, between_samples, r);
    fill_result(e, *run.series, t_drive, scene.system->time(), scale, r);
  } catch (const dem::DemRefusal& e) {
    r.stop = StopReason::refused;
    r.detail = e.what();
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return run;
}

}  // namespace rheovane::campaign
