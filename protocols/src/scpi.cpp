#include "rheovane/protocols/scpi.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace rheovane::protocols::scpi {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::toupper(static_cast<unsigned char>(x)) == std::toupper(static_cast<unsigned char>(y));
         });
}

std::string_view unquote(std::string_view s) {
  s = trim(s);
  if (s.size() >= 2 && (s.front() == '"' || s.front() == '\'') && s.back() == s.front()) {
    s.remove_prefix(1);
    s.remove_suffix(1);
  }
  return s;
}

// Splits on ',' outside quotes.
std::vector<std::string_view> split_fields(std::string_view s, char sep) {
  std::vector<std::string_view> out;
  char quote = 0;
  std::size_t start = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    char c = s[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == sep) {
      out.push_back(s.substr(start, i - start));
      start = i + 1;
    }
  }
  out.push_back(s.substr(start));
  return out;
}

}  // namespace

std::string format_number(double value) {
  if (!std::isfinite(value)) throw std::invalid_argument("SCPI: refusing to format a non-finite number");
  std::array<char, 64> buf{};
  auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), value);
  if (ec != std::errc{}) throw std::runtime_error("SCPI: number formatting failed");
  return std::string(buf.data(), end);
}

std::string format_nr3(double value) {
  std::array<char, 64> buf{};
  std::snprintf(buf.data(), buf.size(), "%+.15E", value);
  return buf.data();
}

std::optional<double> parse_number(std::string_view text, std::string_view unit_suffix) {
  text = trim(text);
  if (!unit_suffix.empty() && text.size() > unit_suffix.size() &&
      iequals(text.substr(text.size() - unit_suffix.size()), unit_suffix)) {
    text = trim(text.substr(0, text.size() - unit_suffix.size()));
  }
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return std::nullopt;
  // Only digits, sign, point and exponent: from_chars would also accept "inf"/"nan".
  for (char c : text) {
    if (!(std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.' || c == 'e' || c == 'E'))
      return std::nullopt;
  }
  double v = 0.0;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc{} || ptr != text.data() + text.size()) return std::nullopt;
  return v;
}

std::optional<bool> parse_bool(std::string_view text) {
  text = trim(text);
  if (text == "1" || iequals(text, "ON")) return true;
  if (text == "0" || iequals(text, "OFF")) return false;
  return std::nullopt;
}

std::optional<ErrorEntry> parse_error(std::string_view reply) {
  reply = trim(reply);
  auto comma = reply.find(',');
  if (comma == std::string_view::npos) return std::nullopt;
  auto code = parse_number(reply.substr(0, comma));
  if (!code || *code != std::floor(*code) || std::fabs(*code) > 1e6) return std::nullopt;
  std::string_view msg = trim(reply.substr(comma + 1));
  if (msg.size() < 2 || msg.front() != '"' || msg.back() != '"') return std::nullopt;
  return ErrorEntry{static_cast<int>(*code), std::string(unquote(msg))};
}

std::string format_error(const ErrorEntry& e) {
  std::string s = e.code >= 0 ? "+" : "";
  s += std::to_string(e.code);
  s += ",\"" + e.message + "\"";
  return s;
}

std::optional<Identity> parse_idn(std::string_view reply) {
  auto f = split_fields(trim(reply), ',');
  if (f.size() != 4) return std::nullopt;
  Identity id{std::string(trim(f[0])), std::string(trim(f[1])), std::string(trim(f[2])), std::string(trim(f[3]))};
  if (id.manufacturer.empty() || id.model.empty()) return std::nullopt;
  return id;
}

std::string format_idn(const Identity& id) {
  return id.manufacturer + "," + id.model + "," + id.serial + "," + id.firmware;
}

std::optional<ApplyReadback> parse_apply(std::string_view reply) {
  std::string_view body = unquote(reply);
  auto space = body.find(' ');
  if (space == std::string_view::npos || space == 0) return std::nullopt;
  ApplyReadback a;
  a.function = upper(body.substr(0, space));
  auto f = split_fields(body.substr(space + 1), ',');
  if (f.size() != 3) return std::nullopt;
  auto fr = parse_number(f[0]);
  auto am = parse_number(f[1]);
  auto of = parse_number(f[2]);
  if (!fr || !am || !of) return std::nullopt;
  a.frequency_hz = *fr;
  a.amplitude = *am;
  a.offset_v = *of;
  return a;
}

std::string format_apply(const ApplyReadback& a) {
  return "\"" + a.function + " " + format_nr3(a.frequency_hz) + "," + format_nr3(a.amplitude) + "," +
         format_nr3(a.offset_v) + "\"";
}

std::optional<std::vector<Command>> parse_program(std::string_view line) {
  std::vector<Command> out;
  std::string path;  // current compound path, e.g. "SOUR1" after "SOUR1:FREQ 5"
  for (std::string_view unit : split_fields(line, ';')) {
    unit = trim(unit);
    if (unit.empty()) continue;  // "CMD;" is legal
    std::size_t ws = 0;
    while (ws < unit.size() && !std::isspace(static_cast<unsigned char>(unit[ws]))) ++ws;
    std::string_view head = unit.substr(0, ws);
    std::string_view rest = trim(unit.substr(ws));
    Command c;
    if (!head.empty() && head.back() == '?') {
      c.query = true;
      head.remove_suffix(1);
    }
    if (head.empty() || head == ":") return std::nullopt;
    for (char ch : head) {
      if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == ':' || ch == '*' || ch == '_')) return std::nullopt;
    }
    if (head.front() == '*') {
      c.header = upper(head);
    } else if (head.front() == ':') {
      c.header = upper(head.substr(1));
    } else {
      c.header = path.empty() ? upper(head) : path + ":" + upper(head);
    }
    if (c.header.find("::") != std::string::npos || c.header.back() == ':') return std::nullopt;
    if (c.header.front() != '*') {
      auto last = c.header.rfind(':');
      path = last == std::string::npos ? std::string() : c.header.substr(0, last);
    }
    if (!rest.empty()) {
      for (std::string_view p : split_fields(rest, ',')) {
        p = trim(p);
        if (p.empty()) return std::nullopt;
        if ((p.front() == '"' || p.front() == '\'') && (p.size() < 2 || p.back() != p.front())) return std::nullopt;
        c.params.emplace_back(p);
      }
    }
    out.push_back(std::move(c));
  }
  return out;
}

namespace {

struct PatternNode {
  std::string_view word;  // mixed case: upper = short form
  bool optional = false;
  bool numeric = false;
};

std::vector<PatternNode> split_pattern(std::string_view pattern) {
  std::vector<PatternNode> nodes;
  std::size_t i = 0;
  while (i < pattern.size()) {
    bool opt = false;
    if (pattern[i] == '[') {
      opt = true;
      ++i;
    }
    if (i < pattern.size() && pattern[i] == ':') ++i;
    std::size_t start = i;
    while (i < pattern.size() && pattern[i] != ':' && pattern[i] != '[' && pattern[i] != ']') ++i;
    std::string_view w = pattern.substr(start, i - start);
    if (i < pattern.size() && pattern[i] == ']') ++i;
    if (w.empty()) continue;
    PatternNode n{w, opt, false};
    if (w.back() == '#') {
      n.numeric = true;
      n.word = w.substr(0, w.size() - 1);
    }
    nodes.push_back(n);
  }
  return nodes;
}

bool node_matches(const PatternNode& p, std::string_view h, int* suffix) {
  std::size_t digits = 0;
  while (digits < h.size() && std::isdigit(static_cast<unsigned char>(h[h.size() - 1 - digits]))) ++digits;
  std::string_view word = h;
  int value = 0;  // 0: no suffix written
  if (digits > 6) return false;  // no instrument has a million channels (found by fuzz_scpi)
  if (digits > 0 && p.numeric) {
    word = h.substr(0, h.size() - digits);
    value = 0;
    for (char c : h.substr(h.size() - digits)) value = value * 10 + (c - '0');
  }
  std::string shortform;
  for (char c : p.word) {
    if (std::isupper(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) || c == '*')
      shortform += c;
  }
  if (!(iequals(word, shortform) || iequals(word, p.word))) return false;
  if (suffix && p.numeric && digits > 0) *suffix = value;
  return true;
}

bool match_from(const std::vector<PatternNode>& p, std::size_t pi, const std::vector<std::string_view>& h,
                std::size_t hi, int* suffix) {
  if (pi == p.size()) return hi == h.size();
  if (hi < h.size() && node_matches(p[pi], h[hi], suffix) && match_from(p, pi + 1, h, hi + 1, suffix)) return true;
  return p[pi].optional && match_from(p, pi + 1, h, hi, suffix);
}

}  // namespace

bool header_matches(std::string_view pattern, std::string_view header, int* suffix) {
  if (!header.empty() && header.front() == ':') header.remove_prefix(1);
  if (!header.empty() && header.back() == '?') header.remove_suffix(1);
  std::vector<std::string_view> h;
  for (std::string_view n : split_fields(header, ':')) {
    if (n.empty()) return false;
    h.push_back(n);
  }
  int local = 0;
  bool ok = match_from(split_pattern(pattern), 0, h, 0, &local);
  if (ok && suffix) *suffix = local;
  return ok;
}

bool is_keyword(std::string_view param, std::string_view pattern) {
  return node_matches(PatternNode{pattern, false, false}, trim(param), nullptr);
}

void LineAssembler::feed(std::string_view bytes) {
  for (char c : bytes) {
    if (c == '\n') {
      if (!discarding_) {
        if (!partial_.empty() && partial_.back() == '\r') partial_.pop_back();
        lines_.push_back(std::move(partial_));
      }
      partial_.clear();
      discarding_ = false;
      continue;
    }
    if (discarding_) continue;
    if (partial_.size() >= max_line_) {
      ++overflows_;
      discarding_ = true;
      partial_.clear();
      continue;
    }
    partial_ += c;
  }
}

std::optional<std::string> LineAssembler::next_line() {
  if (head_ >= lines_.size()) {
    lines_.clear();
    head_ = 0;
    return std::nullopt;
  }
  return std::move(lines_[head_++]);
}

}  // namespace rheovane::protocols::scpi
