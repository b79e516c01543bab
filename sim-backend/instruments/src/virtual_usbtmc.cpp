#include "rheovane/sim/instruments/virtual_usbtmc.hpp"

#include <algorithm>

namespace rheovane::sim::instruments {

namespace tmc = protocols::usbtmc;

bool VirtualUsbtmcDevice::bulk_out(std::span<const std::uint8_t> transfer) {
  std::string why;
  auto m = tmc::parse_transfer(transfer, tmc::Direction::bulk_out, &why);
  std::lock_guard lock(mutex_);
  if (out_halted_) {
    error_ = "bulk-OUT is halted (STALL) until the host sends CLEAR_FEATURE(ENDPOINT_HALT)";
    return false;
  }
  if (!m) {
    error_ = why;
    return false;
  }
  if (m->header.msg_id == tmc::msg::request_dev_dep_msg_in) {
    last_request_attributes_ = m->header.attributes;
    if ((m->header.attributes & tmc::attr_term_char_enabled) && !(options_.device_capabilities & 0x01)) {
      error_ = "REQUEST_DEV_DEP_MSG_IN asks for TermChar, which GET_CAPABILITIES did not offer";
      out_halted_ = true;  // a STALL holds until CLEAR_FEATURE(ENDPOINT_HALT)
      return false;
    }
    request_ = m->header;
    return true;
  }
  if (m->header.msg_id != tmc::msg::dev_dep_msg_out) {
    error_ = "MsgID " + std::to_string(m->header.msg_id) + " not supported";
    return false;
  }
  pending_out_.append(m->payload.begin(), m->payload.end());
  if (!m->eom()) return true;
  std::string message;
  message.swap(pending_out_);
  while (!message.empty() && (message.back() == '\n' || message.back() == '\r')) message.pop_back();
  // One message may hold several program lines; each may answer.
  std::size_t start = 0;
  while (start <= message.size()) {
    std::size_t nl = message.find('\n', start);
    std::string line = message.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
    if (auto reply = device_.handle_line(line)) responses_.push_back(*reply + "\n");
    if (nl == std::string::npos) break;
    start = nl + 1;
  }
  return true;
}

std::optional<std::vector<std::uint8_t>> VirtualUsbtmcDevice::bulk_in(std::size_t max_length) {
  std::lock_guard lock(mutex_);
  if (!fifo_.empty()) {  // during a clear: what was already in the FIFO, read and dropped by the host
    std::vector<std::uint8_t> t;
    t.swap(fifo_);
    return t;
  }
  if (!request_) return std::nullopt;  // no REQUEST_DEV_DEP_MSG_IN: nothing may be sent
  if (current_.empty()) {
    if (responses_.empty()) return std::nullopt;
    if (withhold_ > 0) {
      --withhold_;
      return std::nullopt;  // late: it stays queued and would answer the next request
    }
    current_ = responses_.front();
    responses_.pop_front();
  }
  std::size_t room = max_length > tmc::header_size ? max_length - tmc::header_size : 0;
  std::size_t n = std::min<std::size_t>({current_.size(), request_->transfer_size, room});
  std::span<const std::uint8_t> payload(reinterpret_cast<const std::uint8_t*>(current_.data()), n);
  bool eom = n == current_.size();
  auto t = tmc::make_dev_dep_msg_in(request_->tag, payload, eom);
  if (options_.nonzero_reserved_bytes) {
    t[9] = 0x0A;  // bytes seen from real devices: a TermChar echo and firmware leftovers
    t[10] = 0x5A;
    t[11] = 0x01;
  }
  current_.erase(0, n);
  request_.reset();
  return t;
}

std::vector<std::uint8_t> VirtualUsbtmcDevice::class_request(std::uint8_t request, std::uint16_t value) {
  std::lock_guard lock(mutex_);
  switch (request) {
    case tmc::request::initiate_clear: {
      // A reply already queued sits in the bulk-IN FIFO: the clear completes once it is read.
      std::string stale = !current_.empty() ? current_ : responses_.empty() ? std::string() : responses_.front();
      if (!stale.empty())
        fifo_ = tmc::make_dev_dep_msg_in(request_ ? request_->tag : 1,
                                         {reinterpret_cast<const std::uint8_t*>(stale.data()), stale.size()});
      pending_out_.clear();
      responses_.clear();
      current_.clear();
      request_.reset();
      out_halted_ = out_halted_ || options_.halt_bulk_out_on_clear;
      ++clears_;
      return {tmc::status::success};
    }
    case tmc::request::check_clear_status:
      if (!fifo_.empty()) return {tmc::status::pending, tmc::status_bulk_in_fifo_bit};
      return {tmc::status::success, 0};
    case tmc::request::initiate_abort_bulk_in: {
      // wValue is the bTag of the transfer to abort; the reply echoes it.
      auto tag = static_cast<std::uint8_t>(value & 0xFF);
      if (!request_ || request_->tag != tag) return {tmc::status::transfer_not_in_progress, tag};
      request_.reset();
      current_.clear();
      if (!responses_.empty()) responses_.pop_front();  // the reply that would have answered it
      ++aborts_;
      return {tmc::status::success, tag};
    }
    case tmc::request::check_abort_bulk_in_status: return {tmc::status::success, 0, 0, 0, 0, 0, 0, 0};
    case tmc::request::initiate_abort_bulk_out: return {tmc::status::transfer_not_in_progress, static_cast<std::uint8_t>(value)};
    case tmc::request::check_abort_bulk_out_status: return {tmc::status::success, 0, 0, 0, 0, 0, 0, 0};
    case tmc::request::get_capabilities: {
      std::vector<std::uint8_t> caps(24, 0);
      caps[0] = tmc::status::success;
      caps[2] = 0x00;  // bcdUSBTMC 1.00
      caps[3] = 0x01;
      caps[5] = options_.device_capabilities;
      return caps;
    }
    default: return {tmc::status::failed};
  }
}

void VirtualUsbtmcDevice::clear_halt_bulk_out() {
  std::lock_guard lock(mutex_);
  out_halted_ = false;
  ++halt_clears_;
}

int VirtualUsbtmcDevice::halt_clears() const {
  std::lock_guard lock(mutex_);
  return halt_clears_;
}

bool VirtualUsbtmcDevice::bulk_out_halted() const {
  std::lock_guard lock(mutex_);
  return out_halted_;
}

std::uint8_t VirtualUsbtmcDevice::last_request_attributes() const {
  std::lock_guard lock(mutex_);
  return last_request_attributes_;
}

void VirtualUsbtmcDevice::withhold_responses(int n) {
  std::lock_guard lock(mutex_);
  withhold_ = n;
}

std::string VirtualUsbtmcDevice::last_error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

int VirtualUsbtmcDevice::aborts() const {
  std::lock_guard lock(mutex_);
  return aborts_;
}

int VirtualUsbtmcDevice::clears() const {
  std::lock_guard lock(mutex_);
  return clears_;
}

}  // namespace rheovane::sim::instruments
