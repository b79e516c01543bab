#include "rheovane/daemon/run_point_sink.hpp"

#include <spdlog/fmt/fmt.h>

#include <stdexcept>
#include <utility>

namespace rheovane::daemon {

RunPointSink::RunPointSink(Write write) : write_(std::move(write)) {}

void RunPointSink::expect(const PointSummary& summary) {
  std::lock_guard lock(mutex_);
  summaries_[summary.index] = summary;
}

void RunPointSink::write_point(acq::PointRecord&& record) {
  PointResult point;
  {
    std::lock_guard lock(mutex_);
    const auto it = summaries_.find(record.index);
    if (it == summaries_.end()) {
      throw std::runtime_error(
          fmt::format("the acquisition stored point {} but the sweep gave no summary for it; the point is not written",
                      record.index));
    }
    point.summary = std::move(it->second);
    summaries_.erase(it);
  }
  point.theta = std::move(record.samples[static_cast<std::size_t>(acq::StreamId::theta)]);
  point.dz = std::move(record.samples[static_cast<std::size_t>(acq::StreamId::dz)]);
  if (record.analysis) point.spectrum = std::move(record.analysis->spectrum);
  write_(point);
}

std::size_t RunPointSink::pending() const {
  std::lock_guard lock(mutex_);
  return summaries_.size();
}

}  // namespace rheovane::daemon
