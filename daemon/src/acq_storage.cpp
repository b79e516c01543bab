#include "rheovane/daemon/acq_storage.hpp"

#include <algorithm>

namespace rheovane::daemon::acq {

// ---------------------------------------------------------------- the board

void StorageBoard::begin_run(PointSink* sink) {
  std::lock_guard lock(mutex_);
  sink_ = sink;
  error_.clear();
  submitted_.clear();
  stored_ = 0;
}

void StorageBoard::submit(int index, std::optional<PointAnalysis>&& analysis, bool has_window) {
  std::lock_guard lock(mutex_);
  submitted_[index] = {std::move(analysis), has_window};
}

bool StorageBoard::end_run(std::size_t points, std::chrono::milliseconds timeout, const std::atomic<bool>& running) {
  std::unique_lock lock(mutex_);
  cv_.wait_for(lock, timeout, [&] { return stored_.load() >= points || !running.load(); });
  sink_ = nullptr;
  submitted_.clear();
  // A write already under way still holds the sink: give it the same time again to return, so the
  // caller does not close the file under it (sink_in_use() tells when it did not). A point that
  // write completes counts: the run's file has it (an aborted run failed as "1 of 1 written").
  cv_.wait_for(lock, timeout, [&] { return !sink_busy_; });
  return stored_.load() >= points;
}

bool StorageBoard::sink_in_use() const {
  std::lock_guard lock(mutex_);
  return sink_busy_;
}

std::string StorageBoard::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

void StorageBoard::wake() {
  std::lock_guard lock(mutex_);
  cv_.notify_all();
}

std::size_t StorageBoard::write_ready(std::map<int, WindowRecords>& complete) {
  std::unique_lock lock(mutex_);
  std::size_t written = 0;
  for (auto it = submitted_.begin(); it != submitted_.end();) {
    const auto rec = complete.find(it->first);
    if (it->second.has_window && rec == complete.end()) {
      ++it;
      continue;
    }
    PointRecord record;
    record.index = it->first;
    record.has_window = it->second.has_window;
    record.analysis = std::move(it->second.analysis);
    if (rec != complete.end()) {
      if (record.has_window) record.samples = std::move(rec->second);
      complete.erase(rec);
    }
    submitted_.erase(it);
    written += write_one(lock, std::move(record)) ? 1 : 0;
    it = submitted_.begin();  // the map may have changed while unlocked
  }
  return written;
}

// Calls the sink outside the lock (a slow disk must not block the sweep thread's submit).
bool StorageBoard::write_one(std::unique_lock<std::mutex>& lock, PointRecord&& record) {
  PointSink* sink = sink_;
  sink_busy_ = sink != nullptr;  // end_run waits for this before the sink may go
  lock.unlock();
  std::string error;
  try {
    if (sink) sink->write_point(std::move(record));
  } catch (const std::exception& e) {
    error = e.what();
  }
  lock.lock();
  sink_busy_ = false;
  if (!error.empty()) error_ = error;
  stored_.fetch_add(1);
  cv_.notify_all();
  return true;
}

// ---------------------------------------------------------------- the consumer

StorageConsumer::StorageConsumer(const std::array<double, stream_count>& nominal_rates_hz, Probe probe)
    : probe_(std::move(probe)) {
  // Four seconds of samples per window before a record grows (a longer dwell reallocates).
  for (std::size_t s = 0; s < stream_count; ++s) {
    reserve_[s] = static_cast<std::size_t>(std::max(1.0, nominal_rates_hz[s]) * 4.0);
  }
}

void StorageConsumer::pass(std::size_t s, const PhaseEvent& e) {
  if (e.run > run_) enter_run(e.run);
  const Key key{e.run, e.index};
  switch (e.kind) {
    case PhaseEvent::Kind::point:
      window_[s] = {key, false};
      break;
    case PhaseEvent::Kind::open: {
      window_[s] = {key, true};
      analysis::Series& ser = open_[key].records[s];
      ser.t.reserve(reserve_[s]);
      ser.v.reserve(reserve_[s]);
      ser.valid.reserve(reserve_[s]);
      break;
    }
    case PhaseEvent::Kind::close: {
      window_[s].open = false;
      Open& o = open_[key];  // a window closed at once still yields (empty) records
      if (++o.closed < static_cast<int>(stream_count)) break;
      if (e.run == run_) complete_[e.index] = std::move(o.records);
      open_.erase(key);
      break;
    }
  }
}

void StorageConsumer::take(std::size_t s, const hal::Sample& x) {
  newest_[s] = x.t_s;
  if (!window_[s].open) return;
  analysis::Series& ser = open_[window_[s].point].records[s];
  ser.t.push_back(x.t_s);
  ser.v.push_back(x.value);
  ser.valid.push_back(x.valid ? 1 : 0);
}

void StorageConsumer::enter_run(std::uint32_t run) {
  run_ = run;
  complete_.clear();
  std::erase_if(open_, [&](const auto& entry) { return entry.first.first < run; });
}

void StorageConsumer::begin_turn() { newest_ = {}; }

void StorageConsumer::end_stream(std::size_t s) {
  if (newest_[s] && probe_) probe_(s, *newest_[s]);
}

}  // namespace rheovane::daemon::acq
