// A plan's result as a small NeXus file beside its runs: /entry (NXentry) with the plan and the
// result as JSON text, /entry/runs (NXcollection) with an external link per run to that run's
// /entry, and /entry/data (NXdata) with the result's table (per amplitude, or the averaged
// curve). Written as .part and renamed, like the run files, so a reader never sees half of one.
#include <filesystem>

#include "rheovane/daemon/h5.hpp"
#include "rheovane/daemon/plan_kinds.hpp"
#include "rheovane/daemon/storage.hpp"

namespace rheovane::daemon {
namespace {

std::vector<double> column(const json& rows, const char* key) {
  std::vector<double> v;
  for (const auto& r : rows) v.push_back(r.value(key, json()).is_number() ? r[key].get<double>() : std::nan(""));
  return v;
}

void write_fit(hid_t parent, const char* name, const json& fit, const char* meaning) {
  h5::Handle g = h5::create_group(parent, name, "NXparameters");
  h5::write_attr(g.id(), "meaning", meaning);
  for (const char* key : {"slope", "slope_err", "slope_err_scaled", "intercept", "intercept_err", "chi2"}) {
    if (fit.value(key, json()).is_number()) h5::write_doubles(g.id(), key, {fit[key].get<double>()});
  }
  h5::write_attr(g.id(), "ok", static_cast<std::int64_t>(fit.value("ok", false)));
}

void write_amplitudes(hid_t entry, const json& result) {
  const json& rows = result.at("runs");
  h5::Handle data = h5::create_group(entry, "data", "NXdata");
  h5::write_attr(data.id(), "signal", "f1");
  h5::write_attr(data.id(), "axes", "amplitude");
  h5::write_doubles(data.id(), "amplitude", column(rows, "amplitude_mm"), "mm");
  h5::write_doubles(data.id(), "f1", column(rows, "f1_hz"), "Hz");
  h5::write_doubles(data.id(), "f1_errors", column(rows, "f1_err_hz"), "Hz");
  h5::write_doubles(data.id(), "f1_theory", column(rows, "f1_theory_hz"), "Hz");
  h5::write_doubles(data.id(), "f2", column(rows, "f2_hz"), "Hz");
  h5::write_doubles(data.id(), "omega_max", column(rows, "omega_max_rad_s"), "rad/s");
  h5::write_doubles(data.id(), "omega_max_errors", column(rows, "omega_max_err_rad_s"), "rad/s");
  write_fit(entry, "fit_f1_vs_theory", result.at("f1_vs_theory"), "f1 = slope * sqrt(g/A)/(2 pi)");
  write_fit(entry, "fit_f1_power_law", result.at("f1_power_law"), "ln(f1/Hz) = intercept + slope * ln(A/mm)");
  write_fit(entry, "fit_omega_max", result.at("omega_max_vs_amplitude"), "omega_max = slope * A, slope = b in rad/s per mm");
}

void write_repeats(hid_t entry, const json& result) {
  const json& rows = result.at("curve");
  h5::Handle data = h5::create_group(entry, "data", "NXdata");
  h5::write_attr(data.id(), "signal", "omega_over_omega_max");
  h5::write_attr(data.id(), "axes", "f_over_f1");
  h5::write_doubles(data.id(), "frequency", column(rows, "frequency_hz"), "Hz");
  h5::write_doubles(data.id(), "omega", column(rows, "omega_mean_rad_s"), "rad/s");
  h5::write_doubles(data.id(), "omega_spread", column(rows, "omega_std_rad_s"), "rad/s");
  h5::write_doubles(data.id(), "f_over_f1", column(rows, "f_over_f1"));
  h5::write_doubles(data.id(), "omega_over_omega_max", column(rows, "omega_over_omega_max"));
  h5::write_doubles(data.id(), "omega_over_omega_max_errors", column(rows, "omega_over_omega_max_std"));
}

}  // namespace

std::string write_plan_file(const std::filesystem::path& runs_dir, const QueueItem& item, const json& result) {
  const std::filesystem::path final_path = runs_dir / ("plan-" + item.id + ".nxs");
  const std::filesystem::path part = final_path.string() + ".part";
  {
    h5::Handle file = h5::create_file(part.string());
    h5::Handle entry = h5::create_group(file.id(), "entry", "NXentry");
    h5::write_attr(entry.id(), "queue_item", item.id);
    h5::write_attr(entry.id(), "plan_kind", std::string(to_string(item.kind)));
    h5::write_string(entry.id(), "plan", item.plan.dump());
    h5::write_string(entry.id(), "result", result.dump());
    h5::write_string(entry.id(), "added_by", item.added_by);
    h5::write_string(entry.id(), "start_time", item.started_at);
    h5::write_string(entry.id(), "end_time", utc_now_iso8601());
    h5::Handle runs = h5::create_group(entry.id(), "runs", "NXcollection");
    h5::write_strings(runs.id(), "run_ids", item.run_ids);
    // Relative names: the runs directory can be moved or copied as a whole.
    for (const auto& id : item.run_ids) {
      const std::string target = id + ".h5";
      if (H5Lcreate_external(target.c_str(), "/entry", runs.id(), id.c_str(), H5P_DEFAULT, H5P_DEFAULT) < 0) {
        throw h5::Error("cannot link run " + id + " from " + part.string());
      }
    }
    if (item.kind == PlanKind::amplitudes) write_amplitudes(entry.id(), result);
    if (item.kind == PlanKind::repeats) write_repeats(entry.id(), result);
  }
  std::filesystem::rename(part, final_path);
  return final_path.string();
}

}  // namespace rheovane::daemon
