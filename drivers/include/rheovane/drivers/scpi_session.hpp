#pragma once
// A SCPI conversation with one instrument: commands and queries with a deadline each, the
// error queue drained after every setting command, and reconnect with backoff when the link
// drops. The link underneath is a line-oriented byte stream (TCP 5025, serial) or USBTMC.
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "rheovane/drivers/byte_stream.hpp"
#include "rheovane/drivers/deadline.hpp"
#include "rheovane/hal/status.hpp"
#include "rheovane/protocols/scpi.hpp"

namespace rheovane::drivers {

// Moves whole SCPI messages (one program message out, one response message in).
class ScpiLink {
 public:
  virtual ~ScpiLink() = default;
  virtual hal::Outcome connect(Deadline deadline) = 0;
  virtual void disconnect() = 0;
  [[nodiscard]] virtual bool connected() const = 0;
  virtual hal::Status send(const std::string& message, Deadline deadline) = 0;
  virtual hal::Status receive(std::string& message, Deadline deadline) = 0;
  // Drops stale input (e.g. a reply that arrived after its deadline).
  virtual void flush_input() = 0;
  [[nodiscard]] virtual std::string endpoint() const = 0;
  [[nodiscard]] virtual std::string last_error() const = 0;
};

// '\n'-terminated messages over a ByteStream.
class LineLink final : public ScpiLink {
 public:
  explicit LineLink(std::unique_ptr<ByteStream> stream) : stream_(std::move(stream)) {}
  hal::Outcome connect(Deadline deadline) override;
  void disconnect() override { stream_->close(); }
  [[nodiscard]] bool connected() const override { return stream_->is_open(); }
  hal::Status send(const std::string& message, Deadline deadline) override;
  hal::Status receive(std::string& message, Deadline deadline) override;
  void flush_input() override;
  [[nodiscard]] std::string endpoint() const override { return stream_->endpoint(); }
  [[nodiscard]] std::string last_error() const override { return error_.empty() ? stream_->last_error() : error_; }

 private:
  std::unique_ptr<ByteStream> stream_;
  protocols::scpi::LineAssembler lines_;
  std::string error_;
};

struct ScpiTiming {
  Millis connect_timeout{1000};
  Millis reply_timeout{500};
  Millis backoff_initial{50};
  Millis backoff_max{2000};
};

class ScpiSession {
 public:
  ScpiSession(std::string instrument, std::unique_ptr<ScpiLink> link, ScpiTiming timing = {},
              bool has_error_queue = true);

  // Connects if not connected and the backoff allows; ok when connected.
  hal::Status ensure_connected();
  // A setting command: sends it, then drains SYST:ERR? (when the dialect has one). Any
  // instrument error fails the command, naming it.
  hal::Status command(const std::string& cmd);
  // A query: sends it and waits for one reply line.
  hal::Status query(const std::string& cmd, std::string& reply);
  // query() + parse_number; a reply that is not a number is an error naming it.
  hal::Status query_number(const std::string& cmd, double& value, std::string_view unit_suffix = {});
  // Drains the error queue; errors found are appended to `found`.
  hal::Status drain_errors(std::vector<protocols::scpi::ErrorEntry>& found);

  [[nodiscard]] const std::string& last_error() const { return last_error_; }
  // last_error() without its "instrument at endpoint" prefix: "command 'X': what", for a
  // driver that words the failure around what it was asked to do.
  [[nodiscard]] const std::string& last_detail() const { return last_detail_; }
  [[nodiscard]] std::string endpoint() const { return link_->endpoint(); }
  [[nodiscard]] const std::string& instrument() const { return instrument_; }
  [[nodiscard]] bool connected() const { return link_->connected(); }
  void disconnect() { link_->disconnect(); }
  // Lets the next call reconnect at once (safe_off must not wait out a backoff).
  void reset_backoff() { backoff_.succeeded(); }
  ScpiTiming& timing() { return timing_; }
  [[nodiscard]] int reconnects() const { return reconnects_; }

 private:
  hal::Status fail(hal::Status s, const std::string& cmd, const std::string& what);
  hal::Status exchange(const std::string& cmd, std::string* reply);

  std::string instrument_;
  std::unique_ptr<ScpiLink> link_;
  ScpiTiming timing_;
  bool has_error_queue_;
  Backoff backoff_;
  std::string last_error_, last_detail_;
  bool ever_connected_ = false;
  int reconnects_ = 0;
};

}  // namespace rheovane::drivers
