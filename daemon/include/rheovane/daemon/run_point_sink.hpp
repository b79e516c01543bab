#pragma once
// The acquisition loop's sink for a run: it pairs each record the loop stores (acq::PointRecord,
// the window's samples and analysis under the sweep's point index) with the sweep's summary of
// the point of the same index, and writes the pair (PointResult) where the run keeps its points
// (RunWriter::add_point in the daemon). The loop knows nothing of runs; this is the one place
// that joins what it produced with what the sweep concluded.
//
// Order: the sweep thread gives a point's summary (expect) before it releases the point to the
// loop (AcquisitionLoop::store_point), so the summary is there when the storage thread writes.
#include <cstddef>
#include <functional>
#include <map>
#include <mutex>

#include "rheovane/daemon/acq_loop.hpp"
#include "rheovane/daemon/run.hpp"

namespace rheovane::daemon {

class RunPointSink final : public acq::PointSink {
 public:
  using Write = std::function<void(const PointResult&)>;
  explicit RunPointSink(Write write);

  // Sweep thread: the summary of point `summary.index`, kept until its record comes.
  void expect(const PointSummary& summary);
  // Storage thread: the record of a point, written with its summary. Throws std::runtime_error
  // (nothing written) for a record whose index has no summary; the write's own exceptions pass.
  void write_point(acq::PointRecord&& record) override;
  // Summaries still waiting for their record.
  [[nodiscard]] std::size_t pending() const;

 private:
  Write write_;
  mutable std::mutex mutex_;
  std::map<int, PointSummary> summaries_;
};

}  // namespace rheovane::daemon
