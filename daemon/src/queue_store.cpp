#include "rheovane/daemon/queue_store.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <toml++/toml.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "rheovane/daemon/config.hpp"

namespace rheovane::daemon {
namespace {

namespace fs = std::filesystem;

const bool queue_keys_declared = declare_config_keys("queue", {"max_items", "max_history"});

std::size_t count_key(const toml::table& t, const char* key, std::size_t fallback, const std::string& origin) {
  const auto node = t["queue"][key];
  if (!node) return fallback;
  const auto v = node.value<std::int64_t>();
  if (!v || *v < 1 || *v > 1'000'000) {
    throw ConfigError(fmt::format("{}: [queue] {} must be an integer from 1 to 1000000", origin, key));
  }
  return static_cast<std::size_t>(*v);
}

// The directory entry of a renamed file reaches the disk only with the directory's own fsync.
void sync_directory(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

std::string what_to_do(const fs::path& file) {
  return fmt::format(
      "rheovaned did not start, so nothing in it is lost: repair the file, or move it aside "
      "(mv {0} {0}.bad) to start with an empty queue",
      file.string());
}

}  // namespace

QueueOptions parse_queue_options(std::string_view toml_text, const std::string& origin) {
  (void)queue_keys_declared;
  toml::table t;
  try {
    t = toml::parse(toml_text, origin);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}: not valid TOML: {}", origin, e.source().begin.line, e.description()));
  }
  QueueOptions o;
  o.max_items = count_key(t, "max_items", o.max_items, origin);
  o.max_history = count_key(t, "max_history", o.max_history, origin);
  return o;
}

QueueOptions load_queue_options(const fs::path& config_path) {
  if (config_path.empty()) return {};
  std::ifstream in(config_path);
  if (!in) throw ConfigError(config_path.string() + ": cannot read the configuration file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_queue_options(ss.str(), config_path.string());
}

fs::path queue_file_path(const fs::path& runs_dir) { return runs_dir / "queue.json"; }

PlanQueue load_queue(const fs::path& file, const QueueOptions& options) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return PlanQueue(options.max_items, options.max_history);
  std::ifstream in(file);
  if (!in)
    throw QueueFileError(
        fmt::format("queue file {}: cannot be read ({}); {}", file.string(), std::strerror(errno), what_to_do(file)));
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return PlanQueue::from_json(json::parse(ss.str()), "queue file " + file.string(), options.max_items, options.max_history);
  } catch (const json::parse_error& e) {
    throw QueueFileError(fmt::format("queue file {}: not valid JSON ({}); {}", file.string(), e.what(), what_to_do(file)));
  } catch (const std::runtime_error& e) {
    throw QueueFileError(fmt::format("{}; {}", e.what(), what_to_do(file)));
  }
}

void save_queue(const fs::path& file, const PlanQueue& queue) {
  const std::string text = queue.to_json().dump(1) + "\n";
  const fs::path temporary = file.string() + ".tmp";
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw QueueFileError(fmt::format("cannot write the queue file '{}': {}", temporary.string(), std::strerror(errno)));
  const bool written = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) && ::fsync(fd) == 0;
  const int error = errno;
  ::close(fd);
  if (!written || ::rename(temporary.c_str(), file.c_str()) != 0) {
    ::unlink(temporary.c_str());
    throw QueueFileError(
        fmt::format("cannot write the queue file '{}': {}", file.string(), std::strerror(written ? errno : error)));
  }
  sync_directory(file.parent_path());
}

}  // namespace rheovane::daemon
