// The dashboard's static files: where they are, what a request path may name, and how each is sent.
#include "static_files.hpp"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

#include <fmt/format.h>

namespace rheovane::daemon {
namespace fs = std::filesystem;
namespace {

struct MediaType {
  std::string_view extension;
  std::string_view type;
};

// Only what web/ holds, and what a browser must get right: a module script with another type
// than JavaScript is refused by the browser (strict MIME checking of ES modules).
constexpr std::array<MediaType, 10> media_types{{
    {".html", "text/html; charset=utf-8"},
    {".js", "text/javascript; charset=utf-8"},
    {".mjs", "text/javascript; charset=utf-8"},
    {".css", "text/css; charset=utf-8"},
    {".json", "application/json"},
    {".svg", "image/svg+xml"},
    {".png", "image/png"},
    {".ico", "image/x-icon"},
    {".txt", "text/plain; charset=utf-8"},
    {".map", "application/json"},
}};

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Why a decoded path's segment may not be served, or "" when it may.
std::string segment_refusal(std::string_view segment) {
  if (segment.empty()) return "an empty segment ('//')";
  if (segment == "." || segment == "..") return "a '" + std::string(segment) + "' segment";
  if (segment.front() == '.') return "a hidden file or directory ('" + std::string(segment) + "')";
  if (segment.find('\\') != std::string_view::npos) return "a backslash";
  if (segment.find('\0') != std::string_view::npos) return "a NUL byte";
  return "";
}

bool inside(const fs::path& root, const fs::path& file) {
  std::error_code ec;
  const auto canonical_root = fs::weakly_canonical(root, ec);
  if (ec) return false;
  const auto canonical_file = fs::weakly_canonical(file, ec);
  if (ec) return false;
  const auto [root_end, file_it] = std::mismatch(canonical_root.begin(), canonical_root.end(), canonical_file.begin(),
                                                  canonical_file.end());
  return root_end == canonical_root.end();
}

std::optional<std::string> read_whole(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return std::move(bytes).str();
}

std::string etag_of(const fs::path& file, std::size_t size) {
  std::error_code ec;
  const auto modified = fs::last_write_time(file, ec);
  const auto ticks = ec ? 0 : modified.time_since_epoch().count();
  return fmt::format("\"{:x}-{:x}\"", size, static_cast<unsigned long long>(ticks));
}

}  // namespace

StaticFiles::StaticFiles(std::vector<fs::path> candidates) : candidates_(std::move(candidates)) {
  for (const auto& dir : candidates_) {
    std::error_code ec;
    if (fs::is_regular_file(dir / "index.html", ec)) {
      root_ = dir;
      break;
    }
  }
}

std::vector<fs::path> StaticFiles::default_candidates() {
  std::vector<fs::path> out;
  if (const char* env = std::getenv("RHEOVANE_WEB_DIR"); env && *env) out.emplace_back(env);
  std::error_code ec;
  const auto exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto bin = exe.parent_path();
    out.push_back(bin / "web");
    out.push_back((bin.parent_path() / "share" / "rheovane" / "web").lexically_normal());
  }
  return out;
}

std::string StaticFiles::content_type_of(const fs::path& name) {
  const auto ext = name.extension().string();
  for (const auto& m : media_types) {
    if (m.extension == ext) return std::string(m.type);
  }
  return "application/octet-stream";
}

std::optional<std::string> StaticFiles::percent_decode(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      out += text[i];
      continue;
    }
    if (i + 2 >= text.size()) return std::nullopt;
    const int hi = hex_value(text[i + 1]);
    const int lo = hex_value(text[i + 2]);
    if (hi < 0 || lo < 0) return std::nullopt;
    out += static_cast<char>(hi * 16 + lo);
    i += 2;
  }
  return out;
}

StaticFiles::Result StaticFiles::lookup(std::string_view path) const {
  Result result;
  if (!root_) return result;
  const auto decoded = percent_decode(path);
  if (!decoded) return {Lookup::refused, {}, "a malformed percent escape"};
  if (decoded->empty() || decoded->front() != '/') return {Lookup::refused, {}, "a path that does not start with '/'"};
  std::string relative = decoded->substr(1);
  if (relative.empty()) relative = "index.html";
  fs::path file = *root_;
  std::string_view rest = relative;
  while (true) {
    const auto slash = rest.find('/');
    const auto segment = rest.substr(0, slash);
    if (auto why = segment_refusal(segment); !why.empty()) return {Lookup::refused, {}, why};
    file /= std::string(segment);
    if (slash == std::string_view::npos) break;
    rest.remove_prefix(slash + 1);
  }
  std::error_code ec;
  if (!fs::is_regular_file(file, ec) || !inside(*root_, file)) return result;
  auto body = read_whole(file);
  if (!body) return result;
  result.lookup = Lookup::found;
  result.file.content_type = content_type_of(file);
  result.file.etag = etag_of(file, body->size());
  result.file.cache_control = "no-cache";
  result.file.body = std::move(*body);
  return result;
}

}  // namespace rheovane::daemon
