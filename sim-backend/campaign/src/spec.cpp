#include "rheovane/campaign/spec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "hash.hpp"

namespace rheovane::campaign {
namespace {

// Every error of a spec says where: "FILE:LINE: key 'K': ...".
[[noreturn]] void fail(const std::filesystem::path& file, const toml::node* at, std::string_view key, std::string_view what) {
  const std::string where = at ? fmt::format("{}:{}", file.string(), at->source().begin.line) : file.string();
  throw SpecError(fmt::format("{}: {}{}", where, key.empty() ? "" : fmt::format("key '{}': ", key), what));
}

Value value_of(const std::filesystem::path& file, const toml::node& n, std::string_view key) {
  if (auto v = n.as_integer()) return v->get();
  if (auto v = n.as_floating_point()) return v->get();
  if (auto v = n.as_boolean()) return v->get();
  if (auto v = n.as_string()) return v->get();
  fail(file, &n, key, "a scene value is a number, true/false or a \"string\"");
}

// A table's leaves as dotted keys: "run.settle_time" = 10 and run.settle_time = 10 read the same.
void flatten(const toml::table& t, const std::string& prefix, std::vector<std::pair<std::string, const toml::node*>>& out) {
  for (const auto& [k, node] : t) {
    const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const toml::table* sub = node.as_table()) {
      flatten(*sub, key, out);
    } else {
      out.emplace_back(key, &node);
    }
  }
}

std::vector<std::pair<std::string, const toml::node*>> leaves(const toml::table& t) {
  std::vector<std::pair<std::string, const toml::node*>> out;
  flatten(t, "", out);
  // toml++ keeps a table's keys sorted; the spec's own order (the crossing order) is the file's.
  std::stable_sort(out.begin(), out.end(),
                   [](const auto& a, const auto& b) { return a.second->source().begin < b.second->source().begin; });
  return out;
}

const toml::table& table_at(const std::filesystem::path& file, const toml::table& root, std::string_view name) {
  static const toml::table empty;
  const toml::node* n = root.get(name);
  if (!n) return empty;
  if (!n->is_table()) fail(file, n, name, fmt::format("[{}] must be a table", name));
  return *n->as_table();
}

double number_at(const std::filesystem::path& file, const toml::table& t, std::string_view table, std::string_view key,
                 double fallback, double min, double max) {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  const std::string full = fmt::format("{}.{}", table, key);
  const auto v = n->value<double>();
  if (!v || n->is_boolean()) fail(file, n, full, "expects a number");
  if (!(*v >= min && *v <= max)) fail(file, n, full, fmt::format("{} is outside [{}, {}]", *v, min, max));
  return *v;
}

void refuse_unknown(const std::filesystem::path& file, const toml::table& t, std::string_view table,
                    std::initializer_list<std::string_view> known) {
  for (const auto& [k, node] : t) {
    if (std::find(known.begin(), known.end(), k.str()) != known.end()) continue;
    std::string list;
    for (auto s : known) list += (list.empty() ? "" : ", ") + std::string(s);
    fail(file, &node, table.empty() ? std::string(k.str()) : fmt::format("{}.{}", table, k.str()),
         fmt::format("unknown {}; expected one of: {}", table.empty() ? "top-level key" : "key", list));
  }
}

std::vector<Value> values_of_array(const std::filesystem::path& file, const toml::node& n, const std::string& key) {
  const toml::array* a = n.as_array();
  if (!a) fail(file, &n, key, "a grid key takes a list of values, e.g. [0.9, 0.7]");
  if (a->empty()) fail(file, &n, key, "the list is empty: give at least one value");
  std::vector<Value> out;
  for (const toml::node& e : *a) out.push_back(value_of(file, e, key));
  return out;
}

std::filesystem::path resolve_scene(const std::filesystem::path& file, const toml::table& root) {
  const toml::node* n = root.get("scene");
  if (!n || !n->is_string()) fail(file, n, "scene", "the spec needs scene = \"path/to/scene.toml\"");
  const std::filesystem::path p(n->as_string()->get());
  if (p.is_absolute()) {
    if (std::filesystem::exists(p)) return p;
  } else {
    const auto beside = file.parent_path() / p;
    if (std::filesystem::exists(beside)) return beside;
    if (std::filesystem::exists(p)) return p;
  }
  fail(file, n, "scene",
       fmt::format("no scene file '{}' (looked beside the spec, in {}, and in the working directory)", p.string(),
                   file.parent_path().empty() ? std::string(".") : file.parent_path().string()));
}

void read_grid(const std::filesystem::path& file, const toml::table& grid, CampaignSpec& s) {
  for (const auto& [key, node] : leaves(grid)) {
    if (key == "seeds") {
      for (const Value& v : values_of_array(file, *node, key)) {
        if (!std::holds_alternative<std::int64_t>(v) || std::get<std::int64_t>(v) < 0) {
          fail(file, node, "grid.seeds", "seeds are integers >= 0, e.g. [1, 2, 3]");
        }
        s.seeds.push_back(std::get<std::int64_t>(v));
      }
      continue;
    }
    s.axes.push_back({{key}, {values_of_array(file, *node, key)}});
  }
}

void read_paired_group(const std::filesystem::path& file, const toml::table& group, CampaignSpec& s) {
  Axis axis;
  const toml::node* first = nullptr;
  for (const auto& [key, node] : leaves(group)) {
    axis.keys.push_back(key);
    axis.values.push_back(values_of_array(file, *node, key));
    if (!first) first = node;
    if (axis.values.back().size() != axis.values.front().size()) {
      fail(file, node, key,
           fmt::format("paired keys step together, so their lists need the same length: {} has {}, {} has {}",
                       axis.keys.front(), axis.values.front().size(), key, axis.values.back().size()));
    }
  }
  if (axis.keys.empty()) fail(file, &group, "paired", "a [paired] group needs at least one key");
  s.axes.push_back(std::move(axis));
}

void read_paired(const std::filesystem::path& file, const toml::table& root, CampaignSpec& s) {
  const toml::node* n = root.get("paired");
  if (!n) return;
  if (const toml::table* t = n->as_table()) return read_paired_group(file, *t, s);
  const toml::array* groups = n->as_array();
  if (!groups || !groups->is_array_of_tables()) fail(file, n, "paired", "write [paired] (one group) or [[paired]] (several)");
  for (const toml::node& g : *groups) read_paired_group(file, *g.as_table(), s);
}

void check_keys_once(const std::filesystem::path& file, const CampaignSpec& s) {
  std::set<std::string> seen;
  auto once = [&](const std::string& key) {
    if (!seen.insert(key).second) fail(file, nullptr, key, "is given twice (in [set], [grid] or [paired]): give it once");
  };
  for (const Assignment& a : s.set) once(a.key);
  for (const Axis& ax : s.axes) for (const std::string& k : ax.keys) once(k);
  if (seen.count(std::string(kFOverF1)) && seen.count("drive.frequency")) {
    fail(file, nullptr, kFOverF1, "give the frequency either as drive.frequency or as drive.f_over_f1, not both");
  }
  if (seen.count("scene.seed") && !s.seeds.empty()) fail(file, nullptr, "scene.seed", "give seeds in [grid] seeds only");
}

void read_stop(const std::filesystem::path& file, const toml::table& t, StopRule& r) {
  refuse_unknown(file, t, "stop", {"time", "target_se", "min_time", "check_every"});
  r.time = number_at(file, t, "stop", "time", r.time, 1e-12, 1e12);
  r.target_se = number_at(file, t, "stop", "target_se", r.target_se, 0.0, 1e12);
  r.min_time = number_at(file, t, "stop", "min_time", r.min_time, 0.0, 1e12);
  r.check_every = number_at(file, t, "stop", "check_every", r.check_every, 0.0, 1e12);
}

void read_transient(const std::filesystem::path& file, const toml::table& t, TransientRule& r) {
  refuse_unknown(file, t, "transient", {"block", "batch"});
  r.block = number_at(file, t, "transient", "block", r.block, 1e-12, 1e12);
  const double batch = number_at(file, t, "transient", "batch", r.batch, 1, 1000);
  if (batch != static_cast<int>(batch)) fail(file, t.get("batch"), "transient.batch", "expects a whole number of blocks");
  r.batch = static_cast<int>(batch);
}

std::string default_x_key(const CampaignSpec& s) {
  for (const Axis& ax : s.axes) {
    for (const std::string& k : ax.keys) {
      if (k == kFOverF1 || k == "drive.frequency" || k == "drive.frequency_hz") return k;
    }
  }
  return s.axes.empty() ? std::string() : s.axes.back().keys.front();
}

void read_summary(const std::filesystem::path& file, const toml::table& t, CampaignSpec& s) {
  refuse_unknown(file, t, "summary", {"x"});
  s.x_key = default_x_key(s);
  const toml::node* x = t.get("x");
  if (!x) return;
  if (!x->is_string()) fail(file, x, "summary.x", "expects the name of a [grid] key");
  s.x_key = x->as_string()->get();
  for (const Axis& ax : s.axes) {
    if (std::find(ax.keys.begin(), ax.keys.end(), s.x_key) != ax.keys.end()) return;
  }
  fail(file, x, "summary.x", fmt::format("'{}' is not a [grid] or [paired] key", s.x_key));
}

}  // namespace

std::string to_text(const Value& v) {
  struct Visit {
    std::string operator()(std::int64_t i) const { return fmt::format("{}", i); }
    std::string operator()(double d) const {
      std::string t = fmt::format("{}", d);
      if (t.find_first_of(".eEn") == std::string::npos) t += ".0";  // stays a float when read back
      return t;
    }
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(const std::string& s) const { return fmt::format("\"{}\"", s); }
  };
  return std::visit(Visit{}, v);
}

std::string Point::label() const {
  std::string out;
  for (const Assignment& a : values) out += fmt::format("{}{}={}", out.empty() ? "" : " ", a.key, to_text(a.value));
  if (seed_given) out += fmt::format("{}seed={}", out.empty() ? "" : " ", seed);
  return out;
}

CampaignSpec parse_spec(const std::string& text, const std::filesystem::path& path) {
  toml::table root;
  try {
    root = toml::parse(text, path.string());
  } catch (const toml::parse_error& e) {
    throw SpecError(fmt::format("{}:{}: not valid TOML: {}", path.string(), e.source().begin.line, e.description()));
  }
  refuse_unknown(path, root, "", {"scene", "set", "grid", "paired", "stop", "transient", "summary"});
  CampaignSpec s;
  s.spec_path = path;
  s.scene_path = resolve_scene(path, root);
  std::ifstream in(s.scene_path);
  std::stringstream scene_text;
  scene_text << in.rdbuf();
  s.scene_text = scene_text.str();
  for (const auto& [key, node] : leaves(table_at(path, root, "set"))) s.set.push_back({key, value_of(path, *node, key)});
  read_grid(path, table_at(path, root, "grid"), s);
  read_paired(path, root, s);
  check_keys_once(path, s);
  read_stop(path, table_at(path, root, "stop"), s.stop);
  read_transient(path, table_at(path, root, "transient"), s.transient);
  read_summary(path, table_at(path, root, "summary"), s);
  return s;
}

CampaignSpec load_spec(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw SpecError(fmt::format("{}: cannot read the campaign spec (does the file exist?)", path.string()));
  std::stringstream text;
  text << in.rdbuf();
  return parse_spec(text.str(), path);
}

std::vector<Point> expand(const CampaignSpec& spec) {
  std::string common = fmt::format("v1;scene:{:016x};", fnv1a64(spec.scene_text));
  for (const Assignment& a : spec.set) common += fmt::format("set:{}={};", a.key, to_text(a.value));
  common += fmt::format("stop:{},{},{},{};transient:{},{};", spec.stop.time, spec.stop.target_se, spec.stop.min_time,
                        spec.stop.check_every, spec.transient.block, spec.transient.batch);
  const std::vector<std::int64_t> seeds = spec.seeds.empty() ? std::vector<std::int64_t>{-1} : spec.seeds;
  std::size_t total = seeds.size();
  for (const Axis& ax : spec.axes) total *= ax.size();
  std::vector<Point> points;
  points.reserve(total);
  for (std::size_t n = 0; n < total; ++n) {
    Point p;
    p.index = n;
    std::size_t rest = n;
    const std::size_t s = rest % seeds.size();  // the seed steps fastest, the first axis slowest
    rest /= seeds.size();
    std::vector<std::size_t> at(spec.axes.size());
    for (std::size_t k = spec.axes.size(); k-- > 0;) {
      at[k] = rest % spec.axes[k].size();
      rest /= spec.axes[k].size();
    }
    for (std::size_t k = 0; k < spec.axes.size(); ++k) {
      for (std::size_t j = 0; j < spec.axes[k].keys.size(); ++j) p.values.push_back({spec.axes[k].keys[j], spec.axes[k].values[j][at[k]]});
    }
    p.seed_given = seeds[s] >= 0;
    p.seed = p.seed_given ? seeds[s] : 0;
    p.identity = common;
    for (const Assignment& a : p.values) p.identity += fmt::format("point:{}={};", a.key, to_text(a.value));
    if (p.seed_given) p.identity += fmt::format("seed:{};", p.seed);
    p.id = fmt::format("{:016x}", fnv1a64(p.identity));
    points.push_back(std::move(p));
  }
  return points;
}

}  // namespace rheovane::campaign
