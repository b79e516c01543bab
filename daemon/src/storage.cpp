#include "rheovane/daemon/storage.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>

#include <fcntl.h>
#include <unistd.h>

namespace rheovane::daemon {
namespace {

std::string point_name(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "point_%03d", index);
  return buf;
}

void write_optional(hid_t g, const std::string& name, const std::optional<double>& v, const std::string& units) {
  // NeXus has no null: a missing transition is NaN with a note saying why.
  h5::write_doubles(g, name, {v ? *v : std::numeric_limits<double>::quiet_NaN()}, units);
}

void write_log(hid_t parent, const std::string& name, const analysis::Series& s, const std::string& units,
               const std::string& start_time) {
  h5::Handle g = h5::create_group(parent, name, "NXlog");
  h5::write_doubles(g.id(), "time", s.t, "s");
  h5::write_doubles(g.id(), "value", s.v, units);
  std::vector<std::uint8_t> valid = s.valid;
  if (valid.empty()) valid.assign(s.size(), 1);
  h5::write_bytes(g.id(), "valid", valid);
  h5::write_attr(g.id(), "start", start_time);
}

// The file an HDF5 object is in, for error messages.
std::string file_of(hid_t obj) {
  const ssize_t n = H5Fget_name(obj, nullptr, 0);
  if (n <= 0) return "run file";
  std::string name(static_cast<std::size_t>(n) + 1, '\0');
  H5Fget_name(obj, name.data(), name.size());
  name.resize(static_cast<std::size_t>(n));
  return name;
}

// On disk before it counts: a rename after a power cut must not point at unwritten data.
void sync_path(const std::filesystem::path& p, int flags) {
  const int fd = ::open(p.c_str(), flags | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

}  // namespace

RunWriter::RunWriter(std::filesystem::path part, std::filesystem::path final_path)
    : part_(std::move(part)), final_(std::move(final_path)) {}

RunWriter::RunWriter(const std::filesystem::path& directory, const RunRecord& run)
    : RunWriter(directory / (run.id + ".h5.part"), directory / (run.id + ".h5"), run, Journal::kept) {}

RunWriter::RunWriter(std::filesystem::path part, std::filesystem::path final_path, const RunRecord& run, Journal journal)
    : RunWriter(std::move(part), std::move(final_path)) {
  std::filesystem::create_directories(part_.parent_path());
  // The journal first: a kill while the HDF5 file is being created then still leaves the run's
  // header on disk, and the recovery makes an (empty) interrupted run of it.
  if (journal == Journal::kept) journal_ = std::make_unique<RunJournal>(RunJournal::path_for(part_), run);
  create(run);
}

std::unique_ptr<RunWriter> RunWriter::reopen(const std::filesystem::path& part, const std::filesystem::path& final_path) {
  std::unique_ptr<RunWriter> w(new RunWriter(part, final_path));
  w->file_ = h5::open_file_readwrite(part.string());
  w->entry_ = h5::open_group(w->file_.id(), "entry");
  w->points_ = h5::exists(w->entry_.id(), "points") ? h5::open_group(w->entry_.id(), "points")
                                                     : h5::create_group(w->entry_.id(), "points", "NXcollection");
  return w;
}

void RunWriter::create(const RunRecord& run) {
  file_ = h5::create_file(part_.string());
  h5::write_attr(file_.id(), "NX_class", std::string("NXroot"));
  h5::write_attr(file_.id(), "default", std::string("entry"));
  h5::write_attr(file_.id(), "creator", std::string("rheovane " RHEOVANE_VERSION));
  h5::write_attr(file_.id(), "file_name", final_.filename().string());

  entry_ = h5::create_group(file_.id(), "entry", "NXentry");
  h5::write_attr(entry_.id(), "default", std::string("data"));
  h5::write_attr(entry_.id(), "run_id", run.id);
  h5::write_attr(entry_.id(), "material", run.plan.material);
  h5::write_attr(entry_.id(), "amplitude_mm", run.plan.amplitude_m * 1e3);
  h5::write_attr(entry_.id(), "scene", run.scene);
  h5::write_attr(entry_.id(), "software_version", std::string(RHEOVANE_VERSION));
  h5::write_attr(entry_.id(), "requested_by", run.requested_by);
  h5::write_attr(entry_.id(), "requested_via", run.requested_via);
  h5::write_attr(entry_.id(), "started_by", run.started_by);
  h5::write_string(entry_.id(), "title", "frequency sweep, " + run.plan.material + ", A = " +
                                             std::to_string(run.plan.amplitude_m * 1e3) + " mm");
  h5::write_string(entry_.id(), "start_time", run.start_time);
  h5::write_string(entry_.id(), "program_name", "rheovane " RHEOVANE_VERSION);
  h5::write_string(entry_.id(), "plan", plan_to_json(run.plan).dump());
  {
    h5::Handle sample = h5::create_group(entry_.id(), "sample", "NXsample");
    h5::write_string(sample.id(), "name", run.plan.material);
  }
  {
    h5::Handle instrument = h5::create_group(entry_.id(), "instrument", "NXinstrument");
    h5::write_string(instrument.id(), "name", run.rig);
    h5::write_string(instrument.id(), "scene", run.scene);
    if (!run.scene_text.empty()) h5::write_string(instrument.id(), "scene_text", run.scene_text);
  }
  {
    h5::Handle user = h5::create_group(entry_.id(), "user", "NXuser");
    h5::write_string(user.id(), "name", run.requested_by);
    h5::write_string(user.id(), "connection", run.requested_via);
  }
  points_ = h5::create_group(entry_.id(), "points", "NXcollection");
  h5::flush(file_.id(), "cannot write the run file's header to " + part_.string());
}

RunWriter::~RunWriter() = default;

void RunWriter::add_point(const PointResult& point) {
  if (journal_) journal_->append(point);
  const PointSummary& p = point.summary;
  h5::Handle g = h5::create_group(points_.id(), point_name(p.index), "NXcollection");
  h5::write_attr(g.id(), "frequency_hz", p.frequency_hz);
  h5::write_attr(g.id(), "repeat", static_cast<std::int64_t>(p.repeat));
  h5::write_attr(g.id(), "status", std::string(to_string(p.status)));
  h5::write_attr(g.id(), "message", p.message);
  h5::write_attr(g.id(), "retries", static_cast<std::int64_t>(p.retries));
  h5::write_attr(g.id(), "reason", p.reason);  // why the sweep chose this point
  h5::write_attr(g.id(), "omega_rad_s", p.omega_ok ? p.omega : std::numeric_limits<double>::quiet_NaN());
  h5::write_attr(g.id(), "omega_err_rad_s", p.omega_ok ? p.omega_err : std::numeric_limits<double>::quiet_NaN());
  h5::write_attr(g.id(), "period_doubling_index", p.period_doubling_index);
  h5::write_attr(g.id(), "acquisition_start_s", p.acq_start_s);
  h5::write_attr(g.id(), "settle_taken_s", p.settle_taken_s);
  h5::write_attr(g.id(), "dwell_taken_s", p.dwell_taken_s);
  h5::write_attr(g.id(), "drive_phase_rad", p.drive_phase_rad);  // of the f line in dz at acquisition_start_s
  h5::write_attr(g.id(), "drive_amplitude_m", p.drive_amplitude_m);
  // Samples the drivers reported lost in the window (frame gaps): the records hold only what came.
  h5::write_attr(g.id(), "lost_theta", static_cast<std::int64_t>(p.lost_theta));
  h5::write_attr(g.id(), "lost_dz", static_cast<std::int64_t>(p.lost_dz));
  write_log(g.id(), "theta", point.theta, "rad", utc_now_iso8601());
  write_log(g.id(), "dz", point.dz, "m", utc_now_iso8601());
  {
    h5::Handle s = h5::create_group(g.id(), "spectrum", "NXdata");
    h5::write_attr(s.id(), "signal", std::string("power"));
    h5::write_attr(s.id(), "axes", std::string("frequency"));
    h5::write_doubles(s.id(), "frequency", point.spectrum.frequency_hz, "Hz");
    h5::write_doubles(s.id(), "power", point.spectrum.power, "mm^2/Hz");
    h5::write_long_name(s.id(), "frequency", "frequency (Hz)");
    h5::write_long_name(s.id(), "power", "PSD of the plate's displacement dz (mm^2/Hz)");
  }
  h5::flush(file_.id(), "cannot write point " + std::to_string(p.index) + " to " + part_.string());
}

std::filesystem::path RunWriter::finish(const RunRecord& run) {
  // A file finished in place may hold a part of an earlier attempt at these.
  for (const char* name : {"data", "transitions", "end_time", "status", "status_message", "adaptive"})
    h5::remove_if_exists(entry_.id(), name);
  {
    h5::Handle data = h5::create_group(entry_.id(), "data", "NXdata");
    h5::write_attr(data.id(), "signal", std::string("omega"));
    h5::write_attr(data.id(), "axes", std::string("frequency"));
    h5::write_attr(data.id(), "frequency_indices", static_cast<std::int64_t>(0));
    std::vector<double> f, w, e, rep;
    std::vector<std::string> regime, status, reason;
    for (const auto& p : run.points) {
      reason.push_back(p.reason);
      f.push_back(p.frequency_hz);
      w.push_back(p.omega_ok ? p.omega : std::numeric_limits<double>::quiet_NaN());
      e.push_back(p.omega_ok ? p.omega_err : std::numeric_limits<double>::quiet_NaN());
      rep.push_back(p.repeat);
      regime.push_back(p.regime);
      status.emplace_back(to_string(p.status));
    }
    h5::write_doubles(data.id(), "frequency", f, "Hz");
    h5::write_doubles(data.id(), "omega", w, "rad/s");
    h5::write_doubles(data.id(), "omega_errors", e, "rad/s");
    h5::write_long_name(data.id(), "frequency", "shaker frequency f (Hz)");
    h5::write_long_name(data.id(), "omega", "vane angular velocity omega (rad/s)");
    h5::write_doubles(data.id(), "repeat", rep);
    h5::write_strings(data.id(), "regime", regime);
    h5::write_strings(data.id(), "status", status);
    h5::write_strings(data.id(), "reason", reason);
  }
  {
    h5::Handle t = h5::create_group(entry_.id(), "transitions", "NXcollection");
    const auto& tr = run.transitions;
    write_optional(t.id(), "f1", tr.f1_hz, "Hz");
    write_optional(t.id(), "f1_error", tr.f1_err_hz, "Hz");
    write_optional(t.id(), "f_max", tr.f_max_hz, "Hz");
    write_optional(t.id(), "f2", tr.f2_hz, "Hz");
    write_optional(t.id(), "f2_error", tr.f2_err_hz, "Hz");
    h5::write_doubles(t.id(), "omega_max", {tr.omega_max}, "rad/s");
    h5::write_doubles(t.id(), "omega_max_error", {tr.omega_max_err}, "rad/s");
    h5::write_doubles(t.id(), "f1_theory", {run.f1_theory_hz}, "Hz");
    h5::write_string(t.id(), "note", tr.note);
  }
  h5::write_string(entry_.id(), "end_time", run.end_time);
  h5::write_string(entry_.id(), "status", std::string(to_string(run.state)));
  h5::write_string(entry_.id(), "status_message", run.message);
  h5::write_string(entry_.id(), "ended_by", run.ended_by);
  if (!run.fault.is_null()) h5::write_string(entry_.id(), "fault", run.fault.dump());
  if (!run.adaptive.is_null()) h5::write_string(entry_.id(), "adaptive", run.adaptive.dump());
  points_.reset();
  entry_.reset();
  // Renamed to .h5 only once all of it is on the disk: a file that could not be written whole
  // stays .h5.part, with the points written before the failure readable in it.
  h5::flush(file_.id(), "cannot write the end of the run to " + part_.string());
  file_.close("cannot close " + part_.string());
  sync_path(part_, O_RDONLY);
  std::filesystem::rename(part_, final_);
  sync_path(final_.parent_path(), O_RDONLY | O_DIRECTORY);
  if (journal_) {
    const auto journal = journal_->path();
    journal_.reset();
    std::error_code ec;
    std::filesystem::remove(journal, ec);  // the .h5 is complete: the journal has done its work
  }
  return final_;
}

RunStore::RunStore(std::filesystem::path directory) : dir_(std::move(directory)) {
  std::filesystem::create_directories(dir_);
}

std::string RunStore::new_run_id() {
  std::lock_guard lock(mutex_);
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
  for (;;) {
    std::string id = "run-" + std::string(stamp) + "-" + std::to_string(++counter_);
    if (!std::filesystem::exists(dir_ / (id + ".h5")) && !std::filesystem::exists(dir_ / (id + ".h5.part"))) return id;
  }
}

std::vector<json> RunStore::list() const {
  std::vector<json> runs;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir_, ec)) {
    if (entry.path().extension() != ".h5") continue;
    try {
      runs.push_back(read_run_file(entry.path(), false));
    } catch (const std::exception& e) {
      runs.push_back({{"id", entry.path().stem().string()}, {"state", "unreadable"}, {"message", e.what()}});
    }
  }
  std::sort(runs.begin(), runs.end(), [](const json& a, const json& b) {
    return a.value("start_time", "") > b.value("start_time", "") ||
           (a.value("start_time", "") == b.value("start_time", "") && a.value("id", "") > b.value("id", ""));
  });
  return runs;
}

std::optional<json> RunStore::load(const std::string& id) const {
  if (id.empty() || id.find('/') != std::string::npos || id.find("..") != std::string::npos) return std::nullopt;
  const auto p = path_of(id);
  if (!std::filesystem::exists(p)) return std::nullopt;
  return read_run_file(p, true);
}

std::vector<PointSummary> read_point_summaries(hid_t points_group) {
  std::vector<PointSummary> out;
  for (const std::string& name : h5::child_names(points_group)) {
    if (name.rfind("point_", 0) != 0) continue;
    h5::Handle g = h5::open_group(points_group, name);
    PointSummary p;
    p.index = std::atoi(name.c_str() + 6);
    const auto num = [&](const char* key) { return h5::read_attr_double(g.id(), key).value_or(std::nan("")); };
    p.frequency_hz = num("frequency_hz");
    p.repeat = static_cast<int>(h5::read_attr_double(g.id(), "repeat").value_or(0));
    if (const auto status = h5::read_attr_string(g.id(), "status"))
      p.status = require_point_status(*status, file_of(g.id()) + ": " + name);
    p.message = h5::read_attr_string(g.id(), "message").value_or("");
    p.reason = h5::read_attr_string(g.id(), "reason").value_or("");
    p.omega = num("omega_rad_s");
    p.omega_err = num("omega_err_rad_s");
    p.omega_ok = std::isfinite(p.omega);
    p.period_doubling_index = num("period_doubling_index");
    p.acq_start_s = num("acquisition_start_s");
    p.settle_taken_s = num("settle_taken_s");
    p.dwell_taken_s = num("dwell_taken_s");
    p.drive_phase_rad = num("drive_phase_rad");
    p.drive_amplitude_m = num("drive_amplitude_m");
    p.lost_theta = static_cast<std::size_t>(h5::read_attr_double(g.id(), "lost_theta").value_or(0));
    p.lost_dz = static_cast<std::size_t>(h5::read_attr_double(g.id(), "lost_dz").value_or(0));
    out.push_back(p);
  }
  std::sort(out.begin(), out.end(), [](const PointSummary& a, const PointSummary& b) { return a.index < b.index; });
  return out;
}

json read_run_file(const std::filesystem::path& path, bool with_points) {
  h5::Handle file = h5::open_file_readonly(path.string());
  h5::Handle entry = h5::open_group(file.id(), "entry");
  json j;
  j["id"] = h5::read_attr_string(entry.id(), "run_id").value_or(path.stem().string());
  // A file without a status was never finished by a rheovaned (the recovery finishes every .part).
  const auto state = h5::read_string(entry.id(), "status");
  j["state"] = state ? json(require_run_state(*state, path.string())) : json("incomplete");
  j["message"] = h5::read_string(entry.id(), "status_message").value_or("");
  j["material"] = h5::read_attr_string(entry.id(), "material").value_or("");
  j["amplitude_mm"] = h5::read_attr_double(entry.id(), "amplitude_mm").value_or(0.0);
  j["scene"] = h5::read_attr_string(entry.id(), "scene").value_or("");
  if (with_points && h5::exists(entry.id(), "instrument")) {
    h5::Handle instrument = h5::open_group(entry.id(), "instrument");
    if (auto text = h5::read_string(instrument.id(), "scene_text")) j["scene_text"] = *text;
  }
  j["requested_by"] = h5::read_attr_string(entry.id(), "requested_by").value_or("");
  j["requested_via"] = h5::read_attr_string(entry.id(), "requested_via").value_or("");
  j["started_by"] = h5::read_attr_string(entry.id(), "started_by").value_or("");
  j["ended_by"] = h5::read_string(entry.id(), "ended_by").value_or("");
  if (auto fault = h5::read_string(entry.id(), "fault")) j["fault"] = json::parse(*fault, nullptr, false);
  if (auto adaptive = h5::read_string(entry.id(), "adaptive")) j["adaptive"] = json::parse(*adaptive, nullptr, false);
  j["start_time"] = h5::read_string(entry.id(), "start_time").value_or("");
  j["end_time"] = h5::read_string(entry.id(), "end_time").value_or("");
  j["file"] = path.string();
  if (auto plan = h5::read_string(entry.id(), "plan")) j["plan"] = json::parse(*plan, nullptr, false);
  if (h5::exists(entry.id(), "transitions")) {
    h5::Handle t = h5::open_group(entry.id(), "transitions");
    auto num = [&](const char* name) -> json {
      auto v = h5::read_doubles(t.id(), name);
      return (v.empty() || std::isnan(v[0])) ? json(nullptr) : json(v[0]);
    };
    j["transitions"] = {{"f1_hz", num("f1")},        {"f1_err_hz", num("f1_error")},
                        {"f_max_hz", num("f_max")},  {"f2_hz", num("f2")},
                        {"f2_err_hz", num("f2_error")}, {"omega_max_rad_s", num("omega_max")},
                        {"f1_theory_hz", num("f1_theory")}, {"note", h5::read_string(t.id(), "note").value_or("")}};
  }
  if (h5::exists(entry.id(), "data")) {
    h5::Handle data = h5::open_group(entry.id(), "data");
    const auto f = h5::read_doubles(data.id(), "frequency");
    j["points_done"] = f.size();
    if (with_points) {
      const auto w = h5::read_doubles(data.id(), "omega");
      const auto e = h5::read_doubles(data.id(), "omega_errors");
      const auto rep = h5::read_doubles(data.id(), "repeat");
      const auto regime = h5::read_strings(data.id(), "regime");
      const auto status = h5::read_strings(data.id(), "status");
      // Files written before points had a reason have no such dataset.
      const auto reason = h5::exists(data.id(), "reason") ? h5::read_strings(data.id(), "reason") : std::vector<std::string>{};
      json pts = json::array();
      const bool has_groups = h5::exists(entry.id(), "points");
      h5::Handle groups = has_groups ? h5::open_group(entry.id(), "points") : h5::Handle();
      // A point's message (why it failed, in the driver's words) lives on its own group.
      auto status_of = [&](std::size_t i) {
        return json(require_point_status(status[i], path.string() + ": point " + std::to_string(i)));
      };
      auto message_of = [&](std::size_t i) {
        const std::string name = point_name(static_cast<int>(i));
        if (!has_groups || !h5::exists(groups.id(), name)) return std::string();
        h5::Handle g = h5::open_group(groups.id(), name);
        return h5::read_attr_string(g.id(), "message").value_or("");
      };
      for (std::size_t i = 0; i < f.size(); ++i) {
        auto nn = [](double v) { return std::isnan(v) ? json(nullptr) : json(v); };
        pts.push_back({{"index", i},
                       {"frequency_hz", f[i]},
                       {"omega_rad_s", nn(w.at(i))},
                       {"omega_err_rad_s", nn(e.at(i))},
                       {"repeat", static_cast<int>(rep.at(i))},
                       {"regime", i < regime.size() ? regime[i] : ""},
                       {"status", i < status.size() ? status_of(i) : json("")},
                       {"reason", i < reason.size() ? reason[i] : ""},
                       {"message", message_of(i)}});
      }
      j["points"] = std::move(pts);
    }
  }
  return j;
}

}  // namespace rheovane::daemon
