#pragma once
// The dashboard's files (web/: index.html, its scripts and styles, the charting library), served
// by rheovaned at GET / and below. A pure lookup over a directory found at start: a request path
// in, a file's bytes with their content type and ETag out, or a refusal; no sockets, so the route
// is testable without a server. Nothing outside the chosen directory can be named: the path is
// percent-decoded first, and any segment that is empty, ".", "..", hidden or holds a
// backslash or NUL is refused.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rheovane::daemon {

class StaticFiles {
 public:
  enum class Lookup { found, not_found, refused };

  struct File {
    std::string content_type;
    std::string body;
    std::string etag;           // a strong ETag from the file's size and modification time
    std::string cache_control;  // no-cache: the browser revalidates with If-None-Match (a 304)
  };

  struct Result {
    Lookup lookup = Lookup::not_found;
    File file;           // when found
    std::string reason;  // when refused: what was wrong with the path
  };

  // The first of `candidates` that holds an index.html is the root; none: no files are served
  // and the text page says where they were looked for.
  explicit StaticFiles(std::vector<std::filesystem::path> candidates = {});

  // Where the files are looked for by default: $RHEOVANE_WEB_DIR if set, then beside the running
  // binary (the build tree: BIN_DIR/web), then the install prefix (BIN_DIR/../share/rheovane/web).
  static std::vector<std::filesystem::path> default_candidates();

  [[nodiscard]] bool available() const { return root_.has_value(); }
  [[nodiscard]] const std::vector<std::filesystem::path>& candidates() const { return candidates_; }
  [[nodiscard]] const std::optional<std::filesystem::path>& root() const { return root_; }

  // `path`: the request path without its query ("/", "/app.js", "/lib/uPlot.esm.js"); "/" is
  // index.html. Reads the file on every call (they are small, and an edited page shows at once).
  [[nodiscard]] Result lookup(std::string_view path) const;

  // The media type for a file name's extension ("application/octet-stream" when unknown).
  static std::string content_type_of(const std::filesystem::path& name);
  // "%2e%2e" -> "..", "+" stays "+"; nullopt for a malformed escape ("%zz", "%2").
  static std::optional<std::string> percent_decode(std::string_view text);

 private:
  std::vector<std::filesystem::path> candidates_;
  std::optional<std::filesystem::path> root_;
};

}  // namespace rheovane::daemon
