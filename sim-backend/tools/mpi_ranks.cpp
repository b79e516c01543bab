#include "mpi_ranks.hpp"

#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <thread>

#ifdef RHEOVANE_HAVE_MPI
#include <mpi.h>
#endif

namespace rheovane::campaign::tools {

bool launched_by_mpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"}) {
    if (std::getenv(v)) return true;
  }
  return false;
}

#ifdef RHEOVANE_HAVE_MPI
namespace {

constexpr int kAsk = 1, kGive = 2;

// Polls a request to completion, sleeping between tests.
void wait_on(MPI_Request& req) {
  int done = 0;
  while (true) {
    MPI_Test(&req, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
}

class MpiMaster : public WorkSource {
 public:
  MpiMaster(std::deque<std::size_t> todo, int workers) : todo_(std::move(todo)), workers_left_(workers) {}
  std::optional<std::size_t> next() override {
    serve();
    return take();
  }
  void serve() override {
    int waiting = 0;
    MPI_Status st;
    while (true) {
      MPI_Iprobe(MPI_ANY_SOURCE, kAsk, MPI_COMM_WORLD, &waiting, &st);
      if (!waiting) return;
      answer(st.MPI_SOURCE);
    }
  }
  void finish() override {
    while (workers_left_ > 0) {
      serve();
      if (workers_left_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }

 private:
  std::optional<std::size_t> take() {
    if (todo_.empty()) return std::nullopt;
    const std::size_t n = todo_.front();
    todo_.pop_front();
    return n;
  }
  void answer(int source) {
    int ask = 0;
    MPI_Recv(&ask, 1, MPI_INT, source, kAsk, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    const std::optional<std::size_t> n = take();
    long long give = n ? static_cast<long long>(*n) : -1;
    MPI_Send(&give, 1, MPI_LONG_LONG, source, kGive, MPI_COMM_WORLD);
    if (!n) --workers_left_;
  }
  std::deque<std::size_t> todo_;
  int workers_left_;
};

class MpiWorker : public WorkSource {
 public:
  std::optional<std::size_t> next() override {
    int ask = 1;
    MPI_Send(&ask, 1, MPI_INT, 0, kAsk, MPI_COMM_WORLD);
    long long give = -1;
    MPI_Request req;
    MPI_Irecv(&give, 1, MPI_LONG_LONG, 0, kGive, MPI_COMM_WORLD, &req);
    wait_on(req);
    if (give < 0) return std::nullopt;
    return static_cast<std::size_t>(give);
  }
};

}  // namespace

Ranks start_ranks(int& argc, char**& argv) {
  Ranks r;
  if (!launched_by_mpirun()) return r;
  MPI_Init(&argc, &argv);
  MPI_Comm_rank(MPI_COMM_WORLD, &r.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &r.size);
  r.mpi = true;
  return r;
}

void stop_ranks(const Ranks& r) {
  if (r.mpi) MPI_Finalize();
}

void abort_ranks(const Ranks& r, int code) {
  if (r.mpi && r.size > 1) MPI_Abort(MPI_COMM_WORLD, code);
}

int broadcast_status(const Ranks& r, int status) {
  if (!r.mpi) return status;
  MPI_Request req;
  MPI_Ibcast(&status, 1, MPI_INT, 0, MPI_COMM_WORLD, &req);
  wait_on(req);
  return status;
}

void wait_for_all(const Ranks& r) {
  if (!r.mpi) return;
  MPI_Request req;
  MPI_Ibarrier(MPI_COMM_WORLD, &req);
  wait_on(req);
}

std::unique_ptr<WorkSource> make_work_source(const Ranks& r, std::deque<std::size_t> todo) {
  if (!r.mpi || r.size == 1) return std::make_unique<ListSource>(std::move(todo));
  if (r.rank == 0) return std::make_unique<MpiMaster>(std::move(todo), r.size - 1);
  return std::make_unique<MpiWorker>();
}

#else  // built without MPI: one rank, and a clear refusal under mpirun

Ranks start_ranks(int&, char**&) {
  if (launched_by_mpirun()) {
    throw std::runtime_error(
        "started by mpirun, but this rheovane-sim was built without MPI: install libopenmpi-dev "
        "(scripts/install-deps.sh), reconfigure and rebuild, or run it without mpirun");
  }
  return {};
}
void stop_ranks(const Ranks&) {}
void abort_ranks(const Ranks&, int) {}
int broadcast_status(const Ranks&, int status) { return status; }
void wait_for_all(const Ranks&) {}
std::unique_ptr<WorkSource> make_work_source(const Ranks&, std::deque<std::size_t> todo) {
  return std::make_unique<ListSource>(std::move(todo));
}

#endif

}  // namespace rheovane::campaign::tools
