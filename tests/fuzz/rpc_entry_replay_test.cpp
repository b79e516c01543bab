// The whole-entry fuzz body (fuzz_rpc_entry.cpp) over its seed corpus, which holds the hostile
// inputs of issue 11 (100 000 nested '[' in a parameter, 400 000 as params, 1e400, unknown
// parameters), and over seeded mutations of it, under g++ in CI.
#include "replay.hpp"

namespace {

// Fewer mutations than the codecs get: each input goes through the daemon's handlers, and the
// mutants of the sweep.start seeds start (and abort) real sweeps on the surrogate rig.
TEST(FuzzReplay, RpcEntry) { rheovane::fuzz::replay::replay("rpc_entry", rheovane::fuzz::rpc_entry, 3000); }

}  // namespace
