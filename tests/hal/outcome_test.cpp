// hal::Outcome: success costs no heap allocation (readback() and measure() are polled on the
// status path), a failure keeps the driver's message whole through copies and moves, and the
// comparisons and printing the call sites and tests use behave.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <sstream>

#include "rheovane/hal/status.hpp"
#include "rheovane/sim/rig_factory.hpp"
#include "rheovane/sim/scene.hpp"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// Counts every allocation of this test program, so a test can assert that a call made none.
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace rheovane;

namespace {

long allocations() { return g_allocations.load(std::memory_order_relaxed); }

TEST(Outcome, SuccessCopiesAndMovesWithoutAllocating) {
  const long before = allocations();
  hal::Outcome a = hal::Outcome::success();
  hal::Outcome b = a;
  hal::Outcome c = std::move(b);
  c = a;
  const bool all_ok = a.ok() && c.ok() && a == hal::Status::ok;
  EXPECT_EQ(allocations(), before);
  EXPECT_TRUE(all_ok);
}

TEST(Outcome, FailureKeepsTheDriversMessageThroughCopiesAndMoves) {
  const std::string why =
      "shaker generator (Keysight 33500B) at tcp://127.0.0.1:5025, command ':SOUR1:FREQ 1500': "
      "instrument reported [-222,\"Data out of range\"]";
  hal::Outcome o = hal::Outcome::failure(hal::Status::error, why);
  hal::Outcome moved = std::move(o);
  hal::Outcome copied = moved;
  EXPECT_FALSE(copied.ok());
  EXPECT_EQ(copied, hal::Status::error);
  EXPECT_NE(copied, hal::Status::ok);
  EXPECT_EQ(copied.message, why);
  EXPECT_EQ(copied.describe(), why);
  std::ostringstream os;
  os << copied;
  EXPECT_EQ(os.str(), "error: " + why);
}

TEST(Outcome, DescribeNamesTheStatusWhenADriverGaveNoMessage) {
  EXPECT_EQ(hal::Outcome::failure(hal::Status::timeout, "").describe(), "timeout");
  EXPECT_EQ(hal::Outcome::success().describe(), "ok");
}

TEST(Outcome, TheSurrogatesStatusPollsDoNotAllocate) {
  auto rig = sim::make_virtual_rig(sim::parse_scene("[scene]\nmodel='surrogate'\n", "test.toml"));
  ASSERT_TRUE(rig->shaker().set_sine(100.0, 0.026e-3).ok());
  hal::ShakerReadback sh;
  hal::MotorReadback mo;
  const long before = allocations();
  const hal::Outcome s = rig->shaker().readback(sh);
  const hal::Outcome m = rig->motor().measure(mo);
  const long used = allocations() - before;
  EXPECT_EQ(used, 0);
  EXPECT_TRUE(s.ok() && m.ok());
  EXPECT_TRUE(sh.output_on);
}

TEST(Outcome, TheSurrogatesRefusalSaysWhatWasAskedAndTheRange) {
  auto rig = sim::make_virtual_rig(sim::parse_scene("[scene]\nmodel='surrogate'\n", "test.toml"));
  const hal::Outcome o = rig->shaker().set_sine(5000.0, 0.026e-3);
  EXPECT_EQ(o, hal::Status::out_of_range);
  EXPECT_NE(o.message.find("virtual shaker (surrogate) at inproc://surrogate/shaker"), std::string::npos) << o;
  EXPECT_NE(o.message.find("f = 5000 Hz"), std::string::npos) << o;
  EXPECT_NE(o.message.find("1..2000 Hz"), std::string::npos) << o;
  const hal::Outcome v = rig->motor().set_voltage(40.0);
  EXPECT_EQ(v, hal::Status::out_of_range);
  EXPECT_NE(v.message.find("voltage 40 V is outside 0..30 V"), std::string::npos) << v;
}

}  // namespace
