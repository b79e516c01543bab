#include "rheovane/drivers/usbtmc_link.hpp"

#include <libusb-1.0/libusb.h>

#include <algorithm>
#include <cstdio>
#include <thread>

#include <fmt/format.h>

namespace rheovane::drivers {

namespace tmc = protocols::usbtmc;

namespace {
Millis left(Deadline d) { return std::max(Millis(1), std::chrono::duration_cast<Millis>(d - SteadyClock::now())); }
libusb_context* ctx(void* p) { return static_cast<libusb_context*>(p); }
libusb_device_handle* dev(void* p) { return static_cast<libusb_device_handle*>(p); }
hal::Status map_usb(int r) {
  if (r == LIBUSB_ERROR_TIMEOUT) return hal::Status::timeout;
  if (r == LIBUSB_ERROR_NO_DEVICE || r == LIBUSB_ERROR_NOT_FOUND || r == LIBUSB_ERROR_IO) return hal::Status::not_connected;
  return r < 0 ? hal::Status::error : hal::Status::ok;
}
}  // namespace

// --- libusb seam ------------------------------------------------------------------------------

LibusbBulkSeam::LibusbBulkSeam(std::uint16_t vid, std::uint16_t pid, std::string serial)
    : vid_(vid), pid_(pid), serial_(std::move(serial)) {}

LibusbBulkSeam::~LibusbBulkSeam() {
  close();
  if (context_) libusb_exit(ctx(context_));
}

std::string LibusbBulkSeam::endpoint() const {
  char buf[64];
  std::snprintf(buf, sizeof buf, "usbtmc://%04x:%04x", vid_, pid_);
  return std::string(buf) + (serial_.empty() ? "" : "/" + serial_);
}

hal::Outcome LibusbBulkSeam::open() {
  close();
  if (!context_) {
    libusb_context* c = nullptr;
    if (int r = libusb_init(&c); r != 0) {
      error_ = std::string("libusb_init failed: ") + libusb_error_name(r);
      return hal::Outcome::failure(hal::Status::not_connected, error_);
    }
    context_ = c;
  }
  libusb_device** list = nullptr;
  ssize_t count = libusb_get_device_list(ctx(context_), &list);
  libusb_device_handle* h = nullptr;
  int iface = -1;
  std::uint8_t out = 0, in = 0;
  for (ssize_t i = 0; i < count && !h; ++i) {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(list[i], &d) != 0 || d.idVendor != vid_ || d.idProduct != pid_) continue;
    libusb_config_descriptor* cfg = nullptr;
    if (libusb_get_active_config_descriptor(list[i], &cfg) != 0) continue;
    for (int k = 0; k < cfg->bNumInterfaces && iface < 0; ++k) {
      const libusb_interface_descriptor& alt = cfg->interface[k].altsetting[0];
      if (alt.bInterfaceClass != tmc::interface_class || alt.bInterfaceSubClass != tmc::interface_subclass) continue;
      for (int e = 0; e < alt.bNumEndpoints; ++e) {
        const auto& ep = alt.endpoint[e];
        if ((ep.bmAttributes & 0x03) != LIBUSB_TRANSFER_TYPE_BULK) continue;
        (ep.bEndpointAddress & LIBUSB_ENDPOINT_IN ? in : out) = ep.bEndpointAddress;
      }
      iface = alt.bInterfaceNumber;
    }
    libusb_free_config_descriptor(cfg);
    if (iface < 0) continue;
    if (libusb_open(list[i], &h) != 0) {
      h = nullptr;
      error_ = "found the device but cannot open it (permissions? add a udev rule for " + endpoint() + ")";
      continue;
    }
    if (!serial_.empty() && d.iSerialNumber) {
      unsigned char s[128] = {};
      libusb_get_string_descriptor_ascii(h, d.iSerialNumber, s, sizeof s);
      if (serial_ != reinterpret_cast<char*>(s)) {
        libusb_close(h);
        h = nullptr;
        iface = -1;
      }
    }
  }
  libusb_free_device_list(list, 1);
  if (!h) {
    if (error_.empty()) error_ = "no USBTMC device " + endpoint() + " on the bus (cable, power, VID:PID?)";
    return hal::Outcome::failure(hal::Status::not_connected, error_);
  }
  if (libusb_kernel_driver_active(h, iface) == 1) {
    if (libusb_detach_kernel_driver(h, iface) != 0) {
      libusb_close(h);
      error_ = "cannot detach the usbtmc kernel driver from " + endpoint();
      return hal::Outcome::failure(hal::Status::error, error_);
    }
    reattach_ = true;
  }
  if (int r = libusb_claim_interface(h, iface); r != 0) {
    libusb_close(h);
    error_ = std::string("cannot claim the USBTMC interface: ") + libusb_error_name(r);
    return hal::Outcome::failure(hal::Status::error, error_);
  }
  handle_ = h;
  interface_ = iface;
  ep_out_ = out;
  ep_in_ = in;
  error_.clear();
  return hal::Outcome::success();
}

void LibusbBulkSeam::close() {
  if (!handle_) return;
  libusb_release_interface(dev(handle_), interface_);
  if (reattach_) libusb_attach_kernel_driver(dev(handle_), interface_);
  libusb_close(dev(handle_));
  handle_ = nullptr;
  reattach_ = false;
}

hal::Status LibusbBulkSeam::bulk_out(std::span<const std::uint8_t> bytes, Millis timeout) {
  if (!handle_) return hal::Status::not_connected;
  int done = 0;
  int r = libusb_bulk_transfer(dev(handle_), ep_out_, const_cast<unsigned char*>(bytes.data()),
                               static_cast<int>(bytes.size()), &done, static_cast<unsigned>(timeout.count()));
  if (r != 0) error_ = std::string("bulk-OUT failed: ") + libusb_error_name(r);
  return map_usb(r);
}

hal::Status LibusbBulkSeam::bulk_in(std::span<std::uint8_t> buffer, std::size_t& n, Millis timeout) {
  n = 0;
  if (!handle_) return hal::Status::not_connected;
  int got = 0;
  int r = libusb_bulk_transfer(dev(handle_), ep_in_, buffer.data(), static_cast<int>(buffer.size()), &got,
                               static_cast<unsigned>(timeout.count()));
  n = static_cast<std::size_t>(std::max(got, 0));
  if (r != 0) error_ = std::string("bulk-IN failed: ") + libusb_error_name(r);
  return map_usb(r);
}

hal::Status LibusbBulkSeam::class_request(std::uint8_t request, std::uint16_t value, std::span<std::uint8_t> reply,
                                          std::size_t& n, Millis timeout) {
  n = 0;
  if (!handle_) return hal::Status::not_connected;
  // bmRequestType: device-to-host, class, interface (abort-bulk requests go to the endpoint).
  const bool to_endpoint =
      request == tmc::request::initiate_abort_bulk_in || request == tmc::request::check_abort_bulk_in_status ||
      request == tmc::request::initiate_abort_bulk_out || request == tmc::request::check_abort_bulk_out_status;
  std::uint8_t type = static_cast<std::uint8_t>(
      static_cast<unsigned>(LIBUSB_ENDPOINT_IN) | static_cast<unsigned>(LIBUSB_REQUEST_TYPE_CLASS) |
      static_cast<unsigned>(to_endpoint ? LIBUSB_RECIPIENT_ENDPOINT : LIBUSB_RECIPIENT_INTERFACE));
  std::uint16_t index = to_endpoint
                            ? (request <= tmc::request::check_abort_bulk_out_status ? ep_out_ : ep_in_)
                            : static_cast<std::uint16_t>(interface_);
  int r = libusb_control_transfer(dev(handle_), type, request, value, index, reply.data(),
                                  static_cast<std::uint16_t>(reply.size()), static_cast<unsigned>(timeout.count()));
  if (r < 0) {
    error_ = std::string("class request failed: ") + libusb_error_name(r);
    return map_usb(r);
  }
  n = static_cast<std::size_t>(r);
  return hal::Status::ok;
}

hal::Status LibusbBulkSeam::clear_halt_bulk_out(Millis) {
  if (!handle_) return hal::Status::not_connected;
  int r = libusb_clear_halt(dev(handle_), ep_out_);
  if (r != 0) error_ = std::string("CLEAR_FEATURE(ENDPOINT_HALT) on bulk-OUT failed: ") + libusb_error_name(r);
  return map_usb(r);
}

// --- SCPI over USBTMC ---------------------------------------------------------------------------

hal::Outcome UsbtmcLink::connect(Deadline) {
  error_.clear();
  // A device found on (re)connect may still hold the answer to a query we gave up on.
  needs_clear_ = true;
  hal::Outcome o = seam_->open();
  if (o.ok()) read_capabilities();
  return o;
}

void UsbtmcLink::read_capabilities() {
  std::array<std::uint8_t, tmc::capabilities_size> reply{};
  std::size_t n = 0;
  capabilities_.reset();
  if (seam_->class_request(tmc::request::get_capabilities, 0, reply, n, Millis(200)) != hal::Status::ok) return;
  capabilities_ = tmc::parse_capabilities({reply.data(), n});
}

hal::Status UsbtmcLink::send(const std::string& message, Deadline deadline) {
  error_.clear();
  std::string text = message + "\n";
  std::span<const std::uint8_t> all(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
  for (std::size_t off = 0; off < all.size(); off += max_transfer_) {
    auto chunk = all.subspan(off, std::min<std::size_t>(max_transfer_, all.size() - off));
    bool eom = off + chunk.size() == all.size();
    std::uint8_t tag = tags_.next();
    auto t = tmc::make_dev_dep_msg_out(tag, chunk, eom);
    if (hal::Status s = seam_->bulk_out(t, left(deadline)); s != hal::Status::ok) {
      if (s == hal::Status::timeout) abort_transfer(false, tag);
      needs_clear_ = true;
      return s;
    }
  }
  return hal::Status::ok;
}

hal::Status UsbtmcLink::receive(std::string& message, Deadline deadline) {
  error_.clear();
  message.clear();
  std::vector<std::uint8_t> buf(tmc::header_size + max_transfer_ + 4);
  for (;;) {
    std::uint8_t tag = tags_.next();
    auto req = tmc::make_request_dev_dep_msg_in(
        tag, max_transfer_, uses_term_char() ? std::optional<std::uint8_t>('\n') : std::nullopt);
    if (hal::Status s = seam_->bulk_out(req, left(deadline)); s != hal::Status::ok) {
      needs_clear_ = true;
      return s;
    }
    std::size_t n = 0;
    if (hal::Status s = seam_->bulk_in(buf, n, left(deadline)); s != hal::Status::ok) {
      // The device may still answer this request: abort it now, and clear before the next one.
      if (s == hal::Status::timeout) abort_transfer(true, tag);
      needs_clear_ = true;
      return s;
    }
    auto m = tmc::parse_transfer({buf.data(), n}, tmc::Direction::bulk_in, &error_);
    if (!m) {
      error_ = "bad DEV_DEP_MSG_IN: " + error_;
      needs_clear_ = true;
      return hal::Status::error;
    }
    if (m->header.tag != tag) {
      error_ = "DEV_DEP_MSG_IN answers bTag " + std::to_string(m->header.tag) + ", expected " + std::to_string(tag);
      needs_clear_ = true;
      return hal::Status::error;
    }
    message.append(m->payload.begin(), m->payload.end());
    if (m->eom()) break;
    if (expired(deadline)) return hal::Status::timeout;
  }
  while (!message.empty() && (message.back() == '\n' || message.back() == '\r')) message.pop_back();
  return hal::Status::ok;
}

void UsbtmcLink::drain_bulk_in() {
  std::vector<std::uint8_t> buf(tmc::header_size + max_transfer_ + 4);
  std::size_t n = 0;
  (void)seam_->bulk_in(buf, n, Millis(50));  // discarded: it answered a request we gave up on
}

hal::Status UsbtmcLink::poll_status(std::uint8_t check_request, const char* what) {
  std::array<std::uint8_t, 8> reply{};
  std::size_t n = 0;
  for (int i = 0; i < 100; ++i) {  // the Linux driver's bound on bulk-IN reads during a clear
    if (hal::Status s = seam_->class_request(check_request, 0, reply, n, Millis(200)); s != hal::Status::ok) {
      error_ = std::string(what) + " failed: " + seam_->last_error();
      return s;
    }
    if (n >= 1 && reply[0] == tmc::status::success) return hal::Status::ok;
    if (n < 1 || reply[0] != tmc::status::pending) {
      error_ = fmt::format("{} returned status 0x{:02X}", what, n >= 1 ? reply[0] : 0);
      return hal::Status::error;
    }
    if (n >= 2 && (reply[1] & tmc::status_bulk_in_fifo_bit))
      drain_bulk_in();  // the device finishes only once the host has read what it holds
    else
      std::this_thread::sleep_for(Millis(5));
  }
  error_ = std::string(what) + " still PENDING after 100 polls";
  return hal::Status::timeout;
}

void UsbtmcLink::abort_transfer(bool bulk_in, std::uint8_t tag) {
  std::array<std::uint8_t, 2> reply{};
  std::size_t n = 0;
  std::uint8_t initiate = bulk_in ? tmc::request::initiate_abort_bulk_in : tmc::request::initiate_abort_bulk_out;
  std::uint8_t check = bulk_in ? tmc::request::check_abort_bulk_in_status : tmc::request::check_abort_bulk_out_status;
  if (seam_->class_request(initiate, tag, reply, n, Millis(200)) != hal::Status::ok || n < 1 ||
      reply[0] != tmc::status::success)
    return;  // nothing in progress (or refused): the clear before the next exchange handles it
  if (bulk_in) drain_bulk_in();  // what the device had started to send for this request
  if (poll_status(check, bulk_in ? "CHECK_ABORT_BULK_IN_STATUS" : "CHECK_ABORT_BULK_OUT_STATUS") != hal::Status::ok)
    return;
  if (!bulk_in) (void)seam_->clear_halt_bulk_out(Millis(200));
}

hal::Status UsbtmcLink::clear() {
  std::array<std::uint8_t, 1> reply{};
  std::size_t n = 0;
  hal::Status s = seam_->class_request(tmc::request::initiate_clear, 0, reply, n, Millis(200));
  if (s != hal::Status::ok) {
    error_ = "INITIATE_CLEAR failed: " + seam_->last_error();
  } else if (n < 1 || reply[0] != tmc::status::success) {
    error_ = fmt::format("INITIATE_CLEAR returned status 0x{:02X}", n >= 1 ? reply[0] : 0);
    s = hal::Status::error;
  } else {
    s = poll_status(tmc::request::check_clear_status, "CHECK_CLEAR_STATUS");
  }
  // Even after a failed clear: a bulk-OUT left halted would refuse every later command,
  // safe_off's included.
  if (hal::Status h = seam_->clear_halt_bulk_out(Millis(200)); h != hal::Status::ok && s == hal::Status::ok) {
    error_ = "CLEAR_FEATURE(ENDPOINT_HALT) on bulk-OUT failed: " + seam_->last_error();
    s = h;
  }
  return s;
}

void UsbtmcLink::flush_input() {
  if (!needs_clear_ || !seam_->is_open()) return;
  needs_clear_ = clear() != hal::Status::ok;
}

}  // namespace rheovane::drivers
