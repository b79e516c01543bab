#pragma once
// Which keys a TOML file may hold, and the ones it holds that nothing reads: a typo in a config
// or scene file (max_frequncy_hz, a table [limts]) must stop the program with the file, the line
// and the name it probably meant, instead of being silently ignored. Two ways to know the keys:
// KnownKeys, a registry each owner of a table declares its keys in (the daemon's config), and
// unread_keys, the leaves of a table that a recorder of the lookups did not see (the scenes).
#include <cstddef>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "rheovane/keys/closest.hpp"

namespace rheovane::keys {

struct UnknownKey {
  std::string key;         // dotted path from the root: "limits.max_frequncy_hz", or "limts"
  std::size_t line = 0;    // 1-based line in the file, 0 when the parser gave none
  bool is_table = false;   // a whole table nothing reads
  std::string suggestion;  // the known key or table it probably meant, "" when none is close
};

namespace detail {

inline std::size_t line_of(const toml::node& node) { return static_cast<std::size_t>(node.source().begin.line); }

// Every leaf under `t` as "prefix.key" (arrays, including arrays of tables, are leaves).
inline void collect_leaves(const toml::table& t, const std::string& prefix,
                           std::vector<std::pair<std::string, const toml::node*>>& out) {
  for (const auto& [k, node] : t) {
    const std::string path = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const toml::table* sub = node.as_table()) collect_leaves(*sub, path, out);
    else out.emplace_back(path, &node);
  }
}

inline std::string last_part(const std::string& key) { return key.substr(key.rfind('.') + 1); }

}  // namespace detail

// One line per unknown key: "FILE:LINE: unknown key 'limits.max_frequncy_hz' (did you mean
// 'limits.max_frequency_hz'?)".
inline std::string describe(const std::vector<UnknownKey>& unknown, const std::string& origin) {
  std::string text;
  for (const auto& u : unknown) {
    if (!text.empty()) text += "\n";
    text += origin + (u.line ? ":" + std::to_string(u.line) : std::string()) + ": unknown " +
            (u.is_table ? "table [" + u.key + "]" : "key '" + u.key + "'");
    if (!u.suggestion.empty()) text += " (did you mean " + (u.is_table ? "[" + u.suggestion + "]" : "'" + u.suggestion + "'") + "?)";
  }
  return text;
}

// The registry of a file's tables and keys. Each reader declares the table it owns; a table
// whose reader checks its own keys (e.g. [rig], parsed by the drivers) is declared open.
class KnownKeys {
 public:
  KnownKeys& declare(const std::string& table, std::initializer_list<std::string_view> names) {
    auto& keys = tables_[table];
    for (auto n : names) keys.emplace(n);
    return *this;
  }
  KnownKeys& declare_open(const std::string& table) {
    tables_[table];
    open_.insert(table);
    return *this;
  }
  [[nodiscard]] bool knows(const std::string& table, const std::string& key) const {
    const auto t = tables_.find(table);
    return t != tables_.end() && (open_.count(table) || t->second.count(key));
  }

  // The keys and tables of `root` nobody declared (sorted by table, as toml++ keeps them).
  [[nodiscard]] std::vector<UnknownKey> unknown(const toml::table& root) const {
    std::vector<UnknownKey> out;
    std::vector<std::string> table_names;
    for (const auto& [name, keys] : tables_) table_names.push_back(name);
    for (const auto& [k, node] : root) {
      const std::string name(k.str());
      const toml::table* table = node.as_table();
      if (!table) {
        out.push_back({name, detail::line_of(node), false, closest_key_anywhere(name)});
      } else if (!tables_.count(name)) {
        out.push_back({name, detail::line_of(node), true, closest(name, table_names).value_or("")});
      } else if (!open_.count(name)) {
        unknown_in(name, *table, out);
      }
    }
    return out;
  }

 private:
  void unknown_in(const std::string& name, const toml::table& table, std::vector<UnknownKey>& out) const {
    const auto& keys = tables_.at(name);
    std::vector<std::pair<std::string, const toml::node*>> leaves;
    detail::collect_leaves(table, "", leaves);
    for (const auto& [key, node] : leaves) {
      if (keys.count(key)) continue;
      std::string hint = closest(key, keys).value_or("");
      out.push_back({name + "." + key, detail::line_of(*node), false, hint.empty() ? closest_key_anywhere(key) : name + "." + hint});
    }
  }
  // A key outside its table ("port" at the top, "dwell_s" under [limits]) gets the table it lives in.
  [[nodiscard]] std::string closest_key_anywhere(const std::string& key) const {
    std::vector<std::string> all;
    for (const auto& [table, keys] : tables_) {
      for (const auto& k : keys) all.push_back(table + "." + k);
    }
    for (const auto& full : all) {
      if (detail::last_part(full) == detail::last_part(key)) return full;
    }
    return "";
  }

  std::map<std::string, std::set<std::string, std::less<>>> tables_;
  std::set<std::string> open_;
};

// The leaves under `tables` of `root` that are not in `read` (the keys a recorder saw looked up),
// each with the read key it probably meant: the same name in another table (dem.e_g ->
// contact.e_g), else the closest read name.
inline std::vector<UnknownKey> unread_keys(const toml::table& root, const std::vector<std::string_view>& tables,
                                           const std::set<std::string>& read) {
  std::vector<std::pair<std::string, const toml::node*>> leaves;
  for (std::string_view name : tables) {
    if (const toml::table* sub = root[name].as_table()) detail::collect_leaves(*sub, std::string(name), leaves);
  }
  std::vector<UnknownKey> out;
  for (const auto& [key, node] : leaves) {
    if (read.count(key)) continue;
    std::string hint;
    for (const std::string& known : read) {
      if (detail::last_part(known) == detail::last_part(key)) {
        hint = known;
        break;
      }
    }
    if (hint.empty()) hint = closest(key, read).value_or("");
    out.push_back({key, detail::line_of(*node), false, hint});
  }
  return out;
}

}  // namespace rheovane::keys
