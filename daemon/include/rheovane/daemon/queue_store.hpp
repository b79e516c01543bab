#pragma once
// Where the plan queue lives between restarts: DIR/queue.json in the runs directory, written
// atomically (a temporary file, fsync, rename, fsync of the directory) after every change, so a
// kill -9 or a power cut leaves either the old or the new queue, never half of one. A file that
// cannot be read is refused with what was wrong and what to do; it is never replaced by an
// empty queue. The [queue] table of the config bounds it.
#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "rheovane/daemon/queue_core.hpp"

namespace rheovane::daemon {

struct QueueOptions {
  std::size_t max_items = 1000;    // pending items ([queue] max_items)
  std::size_t max_history = 1000;  // finished items kept ([queue] max_history)
};

// [queue] max_items, max_history from the config file (defaults without one); throws ConfigError.
QueueOptions load_queue_options(const std::filesystem::path& config_path);
QueueOptions parse_queue_options(std::string_view toml_text, const std::string& origin);

// A queue file that exists but cannot be used; the message says which file, why and what to do.
class QueueFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::filesystem::path queue_file_path(const std::filesystem::path& runs_dir);
// The queue in `file`, an empty one when there is no file; throws QueueFileError.
PlanQueue load_queue(const std::filesystem::path& file, const QueueOptions& options);
// Throws QueueFileError when the file cannot be written (the queue in memory has the change; the file keeps the one before).
void save_queue(const std::filesystem::path& file, const PlanQueue& queue);

}  // namespace rheovane::daemon
