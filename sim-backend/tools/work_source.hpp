#pragma once
// Where a rank gets its next campaign point. Points differ in cost (a point stops at its target
// error or its time), so they are handed out one at a time: without MPI from a list; under mpirun
// rank 0 holds the list, computes points like every other rank, and answers the others' requests
// between its own samples (serve), so no rank sits idle while work is left.
#include <cstddef>
#include <deque>
#include <optional>

namespace rheovane::campaign::tools {

class WorkSource {
 public:
  virtual ~WorkSource() = default;
  virtual std::optional<std::size_t> next() = 0;
  virtual void serve() {}   // rank 0: answer waiting requests (called between samples)
  virtual void finish() {}  // rank 0: answer until every other rank has been told there is no more
};

class ListSource : public WorkSource {
 public:
  explicit ListSource(std::deque<std::size_t> todo) : todo_(std::move(todo)) {}
  std::optional<std::size_t> next() override {
    if (todo_.empty()) return std::nullopt;
    const std::size_t n = todo_.front();
    todo_.pop_front();
    return n;
  }

 private:
  std::deque<std::size_t> todo_;
};

}  // namespace rheovane::campaign::tools
