#pragma once
// Single-producer single-consumer lock-free ring buffer: the only channel between a sensor's
// reader thread and each consumer of its samples (storage, analysis). Storage is allocated once,
// at construction; push and pop never allocate, never lock and never block, so the caller
// decides what to do when the ring is full (wait, or drop and count).
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <memory>
#include <new>
#include <span>
#include <type_traits>

namespace rheovane::daemon::acq {

// Keeps the producer's and the consumer's indices on separate cache lines, so the two threads
// do not invalidate each other's line on every element (false sharing).
inline constexpr std::size_t cache_line = 64;

template <class T>
class SpscRing {
 public:
  // Capacity is rounded up to a power of two (index arithmetic by mask).
  explicit SpscRing(std::size_t min_capacity) : capacity_(round_up_pow2(std::max<std::size_t>(min_capacity, 2))),
                                                mask_(capacity_ - 1), slots_(new T[capacity_]) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  [[nodiscard]] std::size_t capacity() const { return capacity_; }

  // Producer side. Copies as many of `items` as fit; returns how many were taken.
  std::size_t push(std::span<const T> items) {
    static_assert(std::is_trivially_copyable_v<T>, "bulk push copies elements");
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (capacity_ - (head - tail_cache_) < items.size()) tail_cache_ = tail_.load(std::memory_order_acquire);
    const std::size_t n = std::min(items.size(), capacity_ - (head - tail_cache_));
    for (std::size_t i = 0; i < n; ++i) slots_[(head + i) & mask_] = items[i];
    head_.store(head + n, std::memory_order_release);
    return n;
  }
  // Producer side, one element by move (for non-trivial T such as notifications).
  bool push_one(T&& item) {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ >= capacity_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ >= capacity_) return false;
    }
    slots_[head & mask_] = std::move(item);
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  // Free slots as the producer sees them (exact for the producer, a lower bound otherwise).
  [[nodiscard]] std::size_t free_space() const {
    return capacity_ - (head_.load(std::memory_order_relaxed) - tail_.load(std::memory_order_acquire));
  }

  // Consumer side. The element at the front, without removing it; nullptr when empty.
  [[nodiscard]] T* front() {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return nullptr;
    }
    return &slots_[tail & mask_];
  }
  void pop_front() { tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release); }
  bool pop_one(T& out) {
    T* f = front();
    if (!f) return false;
    out = std::move(*f);
    pop_front();
    return true;
  }
  // Elements waiting, as the consumer sees them.
  [[nodiscard]] std::size_t size() const {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] bool empty() const { return size() == 0; }

 private:
  static std::size_t round_up_pow2(std::size_t n) {
    std::size_t p = 1;
    while (p < n) p <<= 1;
    return p;
  }

  const std::size_t capacity_;
  const std::size_t mask_;
  std::unique_ptr<T[]> slots_;
  // Producer-owned line: its index and its cached view of the consumer's.
  alignas(cache_line) std::atomic<std::size_t> head_{0};
  std::size_t tail_cache_ = 0;
  // Consumer-owned line.
  alignas(cache_line) std::atomic<std::size_t> tail_{0};
  std::size_t head_cache_ = 0;
};

}  // namespace rheovane::daemon::acq
