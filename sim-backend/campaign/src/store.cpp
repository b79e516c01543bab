#include "rheovane/campaign/store.hpp"

#include <fmt/format.h>
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "h5_util.hpp"
#include "rheovane/campaign/series_h5.hpp"

namespace rheovane::campaign {
namespace {

using nlohmann::json;

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double number_of(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : PointResult::nan;
}

// The result's numbers by their JSON names: one table for writing and reading (NaN is null).
struct NumberField {
  const char* name;
  double PointResult::*member;
};
constexpr NumberField kNumbers[] = {
    {"value", &PointResult::value},
    {"stderr", &PointResult::stderr_},
    {"transient", &PointResult::transient},
    {"t_driven", &PointResult::t_driven},
    {"t_averaged", &PointResult::t_averaged},
    {"wall_s", &PointResult::wall_s},
    {"amplitude", &PointResult::amplitude},
    {"frequency", &PointResult::frequency},
    {"f1", &PointResult::f1},
    {"injected_rate", &PointResult::injected_rate},
    {"dissipated_bottom_rate", &PointResult::bottom_rate},
    {"dissipated_bulk_rate", &PointResult::bulk_rate},
    {"bottom_share", &PointResult::bottom_share},
    {"coordination", &PointResult::coordination},
    {"erot_over_etra", &PointResult::erot_over_etra},
};

json to_json(const PointResult& r) {
  json j = {{"geometry", r.geometry}, {"observable", r.observable}, {"time_unit", r.time_unit},
            {"stderr_converged", r.stderr_converged}, {"transient_found", r.transient_found},
            {"stop", std::string(to_string(r.stop))}, {"detail", r.detail}};
  for (const NumberField& f : kNumbers) j[f.name] = number(r.*f.member);
  return j;
}

PointResult from_json(const json& j) {
  PointResult r;
  r.geometry = j.value("geometry", "");
  r.observable = j.value("observable", "");
  r.time_unit = j.value("time_unit", "");
  r.stderr_converged = j.value("stderr_converged", false);
  r.transient_found = j.value("transient_found", false);
  r.stop = stop_reason_from(j.value("stop", "time")).value_or(StopReason::time);
  r.detail = j.value("detail", "");
  for (const NumberField& f : kNumbers) r.*f.member = number_of(j, f.name);
  return r;
}

// Written beside, then renamed: a reader never sees half a file, a kill leaves only a .part.
void write_atomically(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path part = path.string() + ".part";
  {
    std::ofstream out(part, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) throw std::runtime_error(fmt::format("cannot write {} (disk full or read-only?)", part.string()));
  }
  std::filesystem::rename(part, path);
}

std::string csv_number(double v) { return std::isfinite(v) ? fmt::format("{}", v) : std::string(); }
std::string csv_text(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}
std::string value_text(const Value& v) {
  const std::string t = to_text(v);
  return std::holds_alternative<std::string>(v) ? std::get<std::string>(v) : t;
}

std::vector<PointResult> load_all(const CampaignStore& store, const std::vector<Point>& points) {
  std::vector<PointResult> results;
  for (const Point& p : points) {
    std::optional<PointResult> r = store.load(p);
    if (!r) throw std::runtime_error(fmt::format("point {} ({}) has no result in {}: run the campaign again to finish it",
                                                 p.index, p.label(), store.dir().string()));
    results.push_back(*r);
  }
  return results;
}

double x_of(const CampaignSpec& spec, const Point& p) {
  for (const Assignment& a : p.values) {
    if (a.key != spec.x_key) continue;
    if (const auto* d = std::get_if<double>(&a.value)) return *d;
    if (const auto* i = std::get_if<std::int64_t>(&a.value)) return static_cast<double>(*i);
  }
  return static_cast<double>(p.index);
}

std::string set_label(const CampaignSpec& spec, const Point& p) {
  std::string label;
  for (const Assignment& a : p.values) {
    if (a.key != spec.x_key) label += fmt::format("{}{}={}", label.empty() ? "" : " ", a.key, to_text(a.value));
  }
  return label.empty() ? std::string("all") : label;
}

std::string dataset_name(std::string key) {
  std::replace(key.begin(), key.end(), '.', '_');
  return key;
}

void write_point_entry(hid_t file, const Point& p, const PointResult& r,
                       const std::filesystem::path& series) {
  const hid_t entry = h5::group(file, fmt::format("point_{:04}", p.index), "NXentry");
  h5::string_attribute(entry, "id", p.id);
  h5::string_attribute(entry, "label", p.label());
  h5::string_attribute(entry, "default", "data");
  for (const Assignment& a : p.values) h5::string_attribute(entry, a.key, value_text(a.value));
  if (p.seed_given) h5::double_attribute(entry, "seed", static_cast<double>(p.seed));
  h5::string_dataset(entry, "result", to_json(r).dump());
  h5::dataset(entry, r.observable.empty() ? "value" : r.observable, {r.value}, r.observable == "omega" ? "rad/s" : "d/t0");
  h5::dataset(entry, "stderr", {r.stderr_}, r.observable == "omega" ? "rad/s" : "d/t0");
  // A point the DEM refused while settling has no series: its entry holds the result only.
  const hid_t src = std::filesystem::exists(series) ? H5Fopen(series.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT) : -1;
  if (src >= 0) {
    H5Ocopy(src, "entry/data", entry, "data", H5P_DEFAULT, H5P_DEFAULT);
    H5Fclose(src);
  }
  H5Gclose(entry);
}

void write_set(hid_t summary, std::size_t k, const CampaignSpec& spec, const SetSummary& s, const std::string& unit) {
  const hid_t data = h5::group(summary, fmt::format("set_{}", k), "NXdata");
  const std::string x = spec.x_key.empty() ? std::string("index") : dataset_name(spec.x_key);
  h5::string_attribute(data, "title", s.label);
  h5::string_attribute(data, "signal", "value");
  h5::string_array_attribute(data, "axes", {x});
  h5::dataset(data, x, s.x, spec.x_key == kFOverF1 ? "1" : "");
  h5::dataset(data, "value", s.value, unit);
  h5::dataset(data, "value_errors", s.error, unit);
  h5::dataset(data, "seed_sem", s.seed_sem, unit);
  std::vector<double> seeds(s.seeds.begin(), s.seeds.end());
  h5::dataset(data, "seeds", seeds, "1");
  h5::dataset(data, "frequency", s.frequency, "");
  h5::dataset(data, "coordination", s.coordination, "1");
  h5::dataset(data, "bottom_share", s.bottom_share, "1");
  h5::dataset(data, "erot_over_etra", s.erot_over_etra, "1");
  H5Gclose(data);
}

double mean_of(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? PointResult::nan : s / static_cast<double>(v.size());
}

}  // namespace

CampaignStore::CampaignStore(std::filesystem::path dir) : dir_(std::move(dir)) {}

void CampaignStore::prepare() const {
  std::error_code ec;
  std::filesystem::create_directories(dir_ / "points", ec);
  if (ec) {
    throw std::runtime_error(
        fmt::format("cannot create the campaign folder {}: {} (choose a writable --out)", (dir_ / "points").string(), ec.message()));
  }
}

std::filesystem::path CampaignStore::json_path(const Point& p) const { return dir_ / "points" / (p.id + ".json"); }
std::filesystem::path CampaignStore::h5_path(const Point& p) const { return dir_ / "points" / (p.id + ".h5"); }

std::optional<PointResult> CampaignStore::load(const Point& p) const {
  std::ifstream in(json_path(p));
  if (!in) return std::nullopt;
  const json j = json::parse(in, nullptr, false);
  if (j.is_discarded() || j.value("identity", "") != p.identity || !j.contains("result")) return std::nullopt;
  return from_json(j["result"]);
}

void CampaignStore::save(const CampaignSpec& spec, const Point& p, const PointRun& run) const {
  if (run.series) {
    const std::filesystem::path part = h5_path(p).string() + ".part";
    write_series_h5(part.string(), *run.series, run.notes, spec.scene_text);
    std::filesystem::rename(part, h5_path(p));
  }
  json values = json::object();
  for (const Assignment& a : p.values) values[a.key] = to_text(a.value);
  const json j = {{"identity", p.identity}, {"index", p.index}, {"label", p.label()}, {"values", values},
                  {"seed", p.seed_given ? json(p.seed) : json(nullptr)}, {"result", to_json(run.result)}};
  write_atomically(json_path(p), j.dump(1) + "\n");
}

void CampaignStore::write_points_csv(const CampaignSpec& spec, const std::vector<Point>& points) const {
  const std::vector<PointResult> results = load_all(*this, points);
  std::string out = "index,id";
  std::vector<std::string> keys;
  for (const Axis& ax : spec.axes) for (const std::string& k : ax.keys) keys.push_back(k);
  for (const std::string& k : keys) out += "," + k;
  out += ",seed,amplitude,frequency,f1,f_over_f1,observable,value,stderr,stderr_converged,transient,transient_found,"
         "t_driven,t_averaged,time_unit,wall_s,injected_rate,dissipated_bottom_rate,dissipated_bulk_rate,bottom_share,"
         "coordination,erot_over_etra,stop,detail\n";
  for (std::size_t n = 0; n < points.size(); ++n) {
    const Point& p = points[n];
    const PointResult& r = results[n];
    out += fmt::format("{},{}", p.index, p.id);
    for (const Assignment& a : p.values) out += "," + csv_text(value_text(a.value));
    out += fmt::format(",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                       p.seed_given ? std::to_string(p.seed) : std::string(), csv_number(r.amplitude), csv_number(r.frequency),
                       csv_number(r.f1), csv_number(r.frequency / r.f1), r.observable, csv_number(r.value), csv_number(r.stderr_),
                       r.stderr_converged ? 1 : 0, csv_number(r.transient), r.transient_found ? 1 : 0, csv_number(r.t_driven),
                       csv_number(r.t_averaged), r.time_unit, csv_number(r.wall_s), csv_number(r.injected_rate),
                       csv_number(r.bottom_rate), csv_number(r.bulk_rate), csv_number(r.bottom_share),
                       csv_number(r.coordination), csv_number(r.erot_over_etra), to_string(r.stop), csv_text(r.detail));
  }
  write_atomically(dir_ / "points.csv", out);
}

void CampaignStore::write_campaign_h5(const CampaignSpec& spec, const std::vector<Point>& points) const {
  const std::vector<PointResult> results = load_all(*this, points);
  const std::filesystem::path path = dir_ / "campaign.h5", part = dir_ / "campaign.h5.part";
  const hid_t file = H5Fcreate(part.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) throw std::runtime_error(fmt::format("cannot create {}: check the folder is writable", part.string()));
  try {
    h5::string_attribute(file, "default", "summary");
    for (std::size_t n = 0; n < points.size(); ++n) write_point_entry(file, points[n], results[n], h5_path(points[n]));
    const hid_t summary = h5::group(file, "summary", "NXentry");
    h5::string_dataset(summary, "spec", spec.spec_path.string());
    h5::string_dataset(summary, "scene", spec.scene_text);
    h5::string_attribute(summary, "default", "set_0");
    const std::string unit = !results.empty() && results[0].observable == "omega" ? "rad/s" : "d/t0";
    const std::vector<SetSummary> sets = summarise(spec, points, results);
    for (std::size_t k = 0; k < sets.size(); ++k) write_set(summary, k, spec, sets[k], unit);
    H5Gclose(summary);
  } catch (...) {
    H5Fclose(file);
    throw;
  }
  if (H5Fclose(file) < 0) throw std::runtime_error(fmt::format("cannot close {} (disk full?)", part.string()));
  std::filesystem::rename(part, path);
}

std::vector<SetSummary> summarise(const CampaignSpec& spec, const std::vector<Point>& points,
                                  const std::vector<PointResult>& results) {
  // set label -> x -> the indices of its seeds' points, in the order sets first appear
  std::vector<std::string> order;
  std::map<std::string, std::map<double, std::vector<std::size_t>>> sets;
  for (std::size_t n = 0; n < points.size(); ++n) {
    const std::string label = set_label(spec, points[n]);
    if (!sets.count(label)) order.push_back(label);
    sets[label][x_of(spec, points[n])].push_back(n);
  }
  std::vector<SetSummary> out;
  for (const std::string& label : order) {
    SetSummary s;
    s.label = label;
    for (const auto& [x, members] : sets[label]) {
      std::vector<double> v, e2, f, z, b, rot;
      for (std::size_t n : members) {
        const PointResult& r = results[n];
        if (!std::isfinite(r.value)) continue;
        v.push_back(r.value);
        e2.push_back(r.stderr_ * r.stderr_);
        f.push_back(r.frequency);
        z.push_back(r.coordination);
        b.push_back(r.bottom_share);
        rot.push_back(r.erot_over_etra);
      }
      const double k = static_cast<double>(v.size());
      const double mean = mean_of(v);
      double var = 0.0;
      for (double x1 : v) var += (x1 - mean) * (x1 - mean);
      s.x.push_back(x);
      s.value.push_back(mean);
      s.error.push_back(v.empty() ? PointResult::nan : std::sqrt(mean_of(e2) / k));
      s.seed_sem.push_back(v.size() > 1 ? std::sqrt(var / (k - 1.0) / k) : PointResult::nan);
      s.seeds.push_back(v.size());
      s.frequency.push_back(mean_of(f));
      s.coordination.push_back(mean_of(z));
      s.bottom_share.push_back(mean_of(b));
      s.erot_over_etra.push_back(mean_of(rot));
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace rheovane::campaign
