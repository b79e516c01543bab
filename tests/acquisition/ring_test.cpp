#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "rheovane/daemon/acq_ring.hpp"
#include "rheovane/hal/sample.hpp"

using rheovane::daemon::acq::SpscRing;
using rheovane::hal::Sample;

TEST(SpscRing, CapacityIsAPowerOfTwoAndAFullRingTakesNothing) {
  SpscRing<Sample> r(100);
  EXPECT_EQ(r.capacity(), 128u);
  std::vector<Sample> batch(200);
  EXPECT_EQ(r.push(batch), 128u);
  EXPECT_EQ(r.push(batch), 0u);
  EXPECT_EQ(r.size(), 128u);
  r.pop_front();
  EXPECT_EQ(r.push(batch), 1u);
}

TEST(SpscRing, TwoThreadsPassEveryElementInOrder) {
  constexpr std::size_t total = 2'000'000;
  SpscRing<Sample> r(1024);
  std::thread producer([&] {
    std::vector<Sample> batch(300);
    std::size_t next = 0;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (next < total && std::chrono::steady_clock::now() < deadline) {
      const std::size_t n = std::min<std::size_t>(1 + next % 300, total - next);
      for (std::size_t i = 0; i < n; ++i) batch[i] = {static_cast<double>(next + i), 0.0, true};
      std::size_t done = 0;
      while (done < n && std::chrono::steady_clock::now() < deadline) {
        done += r.push(std::span<const Sample>(batch.data() + done, n - done));
      }
      next += done;
    }
  });
  std::size_t expected = 0;
  bool ordered = true;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (expected < total && std::chrono::steady_clock::now() < deadline) {
    Sample s;
    if (!r.pop_one(s)) continue;
    ordered &= s.t_s == static_cast<double>(expected);
    ++expected;
  }
  producer.join();
  EXPECT_EQ(expected, total);
  EXPECT_TRUE(ordered);
}
