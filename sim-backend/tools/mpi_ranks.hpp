#pragma once
// The campaign's MPI layer (OpenMPI from Debian): started only under mpirun, so the same binary
// without it runs the points one by one and never touches MPI. Rank 0 hands out points on request
// (MpiMaster); the others ask for one at a time (MpiWorker). Waits poll with short sleeps instead of
// MPI's busy-polling, so a rank waiting at the end leaves its core to the ranks still computing.
#include <deque>
#include <memory>
#include <string>

#include "work_source.hpp"

namespace rheovane::campaign::tools {

struct Ranks {
  int rank = 0;
  int size = 1;
  bool mpi = false;  // launched by mpirun and MPI initialised
};

// Initialises MPI when the environment says mpirun started us. Throws std::runtime_error when it
// did but this build has no MPI.
Ranks start_ranks(int& argc, char**& argv);
void stop_ranks(const Ranks& r);
// Ends every rank after a failure on one (a lone rank just returns).
void abort_ranks(const Ranks& r, int code);
bool launched_by_mpirun();

// Rank 0 broadcasts a status (0: go on) to every rank; returns it on all.
int broadcast_status(const Ranks& r, int status);
// Every rank waits here until all have arrived.
void wait_for_all(const Ranks& r);

// Rank 0 gets the list of what to run; every other rank asks it.
std::unique_ptr<WorkSource> make_work_source(const Ranks& r, std::deque<std::size_t> todo);

}  // namespace rheovane::campaign::tools
