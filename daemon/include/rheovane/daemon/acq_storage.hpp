#pragma once
// The acquisition loop's storage side: the board where the sweep thread hands over each point's
// release and the storage thread reports what it wrote, and the consumer that the storage thread
// runs over both streams (it cuts each window's samples into records, joins them with the
// released point's analysis, and gives them to the sink).
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <string>

#include "rheovane/daemon/acq_loop.hpp"

namespace rheovane::daemon::acq {

// Sweep thread <-> storage thread.
class StorageBoard {
 public:
  void begin_run(PointSink* sink);
  void submit(int index, std::optional<PointAnalysis>&& analysis, bool has_window);
  // Waits (up to timeout, or while `running`) for `points` written; see AcquisitionLoop::end_run.
  bool end_run(std::size_t points, std::chrono::milliseconds timeout, const std::atomic<bool>& running);
  [[nodiscard]] bool sink_in_use() const;
  [[nodiscard]] std::string error() const;
  [[nodiscard]] std::uint64_t stored() const { return stored_.load(); }
  // Storage thread: writes every released point whose records are in `complete` (or that has
  // no window), taking its records out; returns how many it wrote.
  std::size_t write_ready(std::map<int, WindowRecords>& complete);
  // Wakes a waiting end_run (the loop is stopping).
  void wake();

 private:
  struct Submitted {
    std::optional<PointAnalysis> analysis;
    bool has_window = true;
  };
  bool write_one(std::unique_lock<std::mutex>& lock, PointRecord&& record);

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::map<int, Submitted> submitted_;
  PointSink* sink_ = nullptr;
  bool sink_busy_ = false;
  std::string error_;
  std::atomic<std::uint64_t> stored_{0};
};

// The storage thread's state; walk_stream calls pass() and take() in stamp order.
class StorageConsumer {
 public:
  using Probe = std::function<void(std::size_t stream, double newest_t_s)>;
  StorageConsumer(const std::array<double, stream_count>& nominal_rates_hz, Probe probe);

  void pass(std::size_t s, const PhaseEvent& e);
  void take(std::size_t s, const hal::Sample& x);
  // Before a turn over the streams / after each stream's walk (the benchmark probe).
  void begin_turn();
  void end_stream(std::size_t s);
  // This run's points whose records are complete, by index.
  std::map<int, WindowRecords>& complete() { return complete_; }

 private:
  using Key = std::pair<std::uint32_t, int>;  // run, point index
  struct Window {
    Key point{0, -1};
    bool open = false;
  };
  struct Open {
    WindowRecords records;
    int closed = 0;  // streams that have closed it
  };
  // An event of a newer run: records of earlier runs that never completed (the run ended
  // first) are dropped.
  void enter_run(std::uint32_t run);

  std::array<std::size_t, stream_count> reserve_{};
  Probe probe_;
  std::array<Window, stream_count> window_{};
  std::map<Key, Open> open_;
  std::map<int, WindowRecords> complete_;
  std::uint32_t run_ = 0;
  std::array<std::optional<double>, stream_count> newest_{};
};

}  // namespace rheovane::daemon::acq
