#include "rheovane/drivers/scpi_session.hpp"

#include <array>

#include "rheovane/drivers/driver_error.hpp"

namespace rheovane::drivers {

namespace scpi = protocols::scpi;

hal::Outcome LineLink::connect(Deadline deadline) {
  lines_.clear();
  error_.clear();
  return stream_->open(deadline);
}

hal::Status LineLink::send(const std::string& message, Deadline deadline) {
  error_.clear();
  std::string framed = message + "\n";
  return stream_->write_all({reinterpret_cast<const std::uint8_t*>(framed.data()), framed.size()}, deadline);
}

hal::Status LineLink::receive(std::string& message, Deadline deadline) {
  error_.clear();
  std::array<std::uint8_t, 512> buf{};
  for (;;) {
    if (auto line = lines_.next_line()) {
      message = std::move(*line);
      return hal::Status::ok;
    }
    std::size_t n = 0;
    hal::Status s = stream_->read_some(buf, n, deadline);
    if (s != hal::Status::ok) return s;
    lines_.feed({reinterpret_cast<const char*>(buf.data()), n});
  }
}

void LineLink::flush_input() {
  lines_.clear();
  stream_->discard_input();
}

ScpiSession::ScpiSession(std::string instrument, std::unique_ptr<ScpiLink> link, ScpiTiming timing,
                         bool has_error_queue)
    : instrument_(std::move(instrument)),
      link_(std::move(link)),
      timing_(timing),
      has_error_queue_(has_error_queue),
      backoff_(timing.backoff_initial, timing.backoff_max) {}

hal::Status ScpiSession::fail(hal::Status s, const std::string& cmd, const std::string& what) {
  last_error_ = describe_failure(instrument_, link_->endpoint(), cmd, what);
  last_detail_ = cmd.empty() ? what : "command '" + cmd + "': " + what;
  return s;
}

hal::Status ScpiSession::ensure_connected() {
  if (link_->connected()) return hal::Status::ok;
  if (!backoff_.ready()) {
    return fail(hal::Status::not_connected, "",
                "not connected; next reconnect attempt in " + std::to_string(backoff_.current_delay().count()) +
                    " ms (last: " + link_->last_error() + ")");
  }
  hal::Outcome o = link_->connect(deadline_in(timing_.connect_timeout));
  if (!o.ok()) {
    backoff_.failed();
    return fail(o.status, "", "cannot connect: " + o.message + "; check that the instrument is on and reachable");
  }
  if (ever_connected_) ++reconnects_;
  ever_connected_ = true;
  backoff_.succeeded();
  return hal::Status::ok;
}

hal::Status ScpiSession::exchange(const std::string& cmd, std::string* reply) {
  if (hal::Status s = ensure_connected(); s != hal::Status::ok) return s;
  link_->flush_input();
  Deadline deadline = deadline_in(timing_.reply_timeout);
  if (hal::Status s = link_->send(cmd, deadline); s != hal::Status::ok) {
    std::string why = link_->last_error();
    link_->disconnect();
    backoff_.failed();
    return fail(s, cmd, "send failed: " + why);
  }
  if (!reply) return hal::Status::ok;
  hal::Status s = link_->receive(*reply, deadline);
  if (s != hal::Status::ok) {
    std::string why = link_->last_error();
    // A reply that may still arrive would answer the next query: drop the link and reconnect.
    link_->disconnect();
    if (s != hal::Status::timeout) backoff_.failed();
    return fail(s, cmd,
                s == hal::Status::timeout
                    ? "no reply within " + std::to_string(timing_.reply_timeout.count()) + " ms"
                    : why);
  }
  return hal::Status::ok;
}

hal::Status ScpiSession::drain_errors(std::vector<scpi::ErrorEntry>& found) {
  if (!has_error_queue_) return hal::Status::ok;
  for (int i = 0; i < scpi::max_error_queue_drain; ++i) {
    std::string reply;
    if (hal::Status s = exchange("SYST:ERR?", &reply); s != hal::Status::ok) return s;
    auto e = scpi::parse_error(reply);
    if (!e) return fail(hal::Status::error, "SYST:ERR?", "unparsable error-queue reply '" + reply + "'");
    if (!e->is_error()) return hal::Status::ok;
    found.push_back(*e);
  }
  return fail(hal::Status::error, "SYST:ERR?", "error queue did not empty after " +
                                                   std::to_string(scpi::max_error_queue_drain) + " reads");
}

hal::Status ScpiSession::command(const std::string& cmd) {
  if (hal::Status s = exchange(cmd, nullptr); s != hal::Status::ok) return s;
  std::vector<scpi::ErrorEntry> errors;
  std::string saved;
  if (hal::Status s = drain_errors(errors); s != hal::Status::ok) {
    saved = last_error_;
    return fail(s, cmd, "could not check the error queue after the command (" + saved + ")");
  }
  if (!errors.empty()) {
    std::string what = "instrument reported";
    for (const auto& e : errors) what += " [" + scpi::format_error(e) + "]";
    return fail(hal::Status::error, cmd, what);
  }
  return hal::Status::ok;
}

hal::Status ScpiSession::query(const std::string& cmd, std::string& reply) { return exchange(cmd, &reply); }

hal::Status ScpiSession::query_number(const std::string& cmd, double& value, std::string_view unit_suffix) {
  std::string reply;
  if (hal::Status s = query(cmd, reply); s != hal::Status::ok) return s;
  auto v = scpi::parse_number(reply, unit_suffix);
  if (!v) return fail(hal::Status::error, cmd, "reply '" + reply + "' is not a number");
  value = *v;
  return hal::Status::ok;
}

}  // namespace rheovane::drivers
