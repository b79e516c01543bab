#pragma once
// The RPC server's abuse limits that are not Beast options: connections in total and per client
// address (what a flood of idle connections runs into), and the request rate of one connection
// (a token bucket). Small and lock-cheap; used from the I/O threads.
#include <algorithm>
#include <chrono>
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace rheovane::daemon {

// Requests per second with bursts: `rate` tokens a second into a bucket of `burst`; each
// request takes one. Not thread-safe (one per connection, used on its strand).
class TokenBucket {
 public:
  TokenBucket(double rate, double burst) : rate_(rate), burst_(std::max(1.0, burst)), tokens_(burst_) {}
  bool take() {
    const auto now = std::chrono::steady_clock::now();
    tokens_ = std::min(burst_, tokens_ + std::chrono::duration<double>(now - last_).count() * rate_);
    last_ = now;
    if (tokens_ < 1.0) return false;
    tokens_ -= 1.0;
    return true;
  }

 private:
  double rate_;
  double burst_;
  double tokens_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

enum class Admission { admitted, over_total, over_per_address };

// Counts open connections; a connection holds a slot (released when its last owner drops it).
class ConnectionLimiter {
 public:
  ConnectionLimiter(std::size_t total, std::size_t per_address) : total_limit_(total), per_address_limit_(per_address) {}

  using Slot = std::shared_ptr<void>;
  // A slot for a connection from `address`, or null with `why` set when a limit is reached.
  Slot admit(const std::string& address, Admission& why) {
    const std::lock_guard lock(mutex_);
    if (total_ >= total_limit_) {
      why = Admission::over_total;
      return nullptr;
    }
    auto& from_address = per_address_[address];
    if (from_address >= per_address_limit_) {
      why = Admission::over_per_address;
      return nullptr;
    }
    ++from_address;
    ++total_;
    why = Admission::admitted;
    return Slot(static_cast<void*>(this), [this, address](void*) { release(address); });
  }
  [[nodiscard]] std::size_t open() const {
    const std::lock_guard lock(mutex_);
    return total_;
  }

 private:
  void release(const std::string& address) {
    const std::lock_guard lock(mutex_);
    --total_;
    if (auto it = per_address_.find(address); it != per_address_.end() && --it->second == 0) per_address_.erase(it);
  }

  const std::size_t total_limit_;
  const std::size_t per_address_limit_;
  mutable std::mutex mutex_;
  std::size_t total_ = 0;
  std::map<std::string, std::size_t> per_address_;
};

}  // namespace rheovane::daemon
