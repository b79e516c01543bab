// Runs every codec's fuzz body over its seed corpus and seeded mutations (replay.hpp).
#include "replay.hpp"

namespace {

using rheovane::fuzz::replay::replay;

TEST(FuzzReplay, Scpi) { replay("scpi", rheovane::fuzz::scpi); }
TEST(FuzzReplay, OptoNcdt) { replay("optoncdt", rheovane::fuzz::optoncdt); }
TEST(FuzzReplay, Canopen) { replay("canopen", rheovane::fuzz::canopen); }
TEST(FuzzReplay, Usbtmc) { replay("usbtmc", rheovane::fuzz::usbtmc); }

}  // namespace
