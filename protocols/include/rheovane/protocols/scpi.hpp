#pragma once
// SCPI codec (IEEE 488.2 / SCPI-1999), pure: text in, values out. Used by the drivers to
// format commands and parse replies, and by the virtual instruments to parse programs and
// format replies, so both ends of the wire share one definition of the dialect.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rheovane::protocols::scpi {

// --- numbers -------------------------------------------------------------------------------
// Shortest text that parses back to exactly the same double (std::to_chars), in a form every
// SCPI instrument accepts as <NRf> ("5000", "0.0125", "1.5e-05"). Throws on NaN/inf: a
// setpoint that is not a number must never reach an instrument.
std::string format_number(double value);
// <NR1>/<NR2>/<NR3> with optional sign, surrounding blanks and an optional unit suffix that the
// caller names ("V", "A", "HZ"; case-insensitive). Returns nullopt on anything else.
std::optional<double> parse_number(std::string_view text, std::string_view unit_suffix = {});
// How the 33500B formats numbers in APPL? and FREQ?: "+5.000000000000000E+03".
std::string format_nr3(double value);
// "1"/"0"/"ON"/"OFF" (case-insensitive).
std::optional<bool> parse_bool(std::string_view text);

// --- replies -------------------------------------------------------------------------------
struct ErrorEntry {
  int code = 0;
  std::string message;
  [[nodiscard]] bool is_error() const { return code != 0; }
};
// SYST:ERR? reply: '+0,"No error"', '-222,"Data out of range"'.
std::optional<ErrorEntry> parse_error(std::string_view reply);
std::string format_error(const ErrorEntry& e);
inline constexpr int max_error_queue_drain = 32;  // a queue deeper than this is a broken device

struct Identity {
  std::string manufacturer, model, serial, firmware;
};
// *IDN? reply: four comma-separated fields.
std::optional<Identity> parse_idn(std::string_view reply);
std::string format_idn(const Identity& id);

struct ApplyReadback {
  std::string function;  // "SIN", "SQU", ...
  double frequency_hz = 0.0;
  double amplitude = 0.0;  // in the current VOLT:UNIT
  double offset_v = 0.0;
};
// APPL? reply: '"SIN +5.0E+03,+3.0E+00,-2.5E+00"' (quotes optional).
std::optional<ApplyReadback> parse_apply(std::string_view reply);
std::string format_apply(const ApplyReadback& a);

// --- server side ---------------------------------------------------------------------------
struct Command {
  std::string header;               // full path, upper case, no leading ':' ("SOUR1:FREQ", "*IDN")
  bool query = false;               // header ended in '?'
  std::vector<std::string> params;  // comma-separated parameters, trimmed, quotes kept
};
// Splits one program message ("FREQ 5;VOLT 2;:OUTP ON") into commands, applying the SCPI
// compound-header rule: after ';' a header without a leading ':' is relative to the previous
// command's path (minus its last node); common commands ('*') do not change the path.
// Returns nullopt on a syntax error (unbalanced quote, empty header).
std::optional<std::vector<Command>> parse_program(std::string_view line);

// Matches a header against a SCPI pattern: nodes separated by ':'; upper case letters are the
// short form, the whole word the long form ("FREQuency" matches FREQ and FREQUENCY); a '#'
// allows a numeric suffix (written to *suffix; 0 when absent); "[NODE]" is optional.
// Example: "[SOURce#]:VOLTage[:LEVel][:IMMediate][:AMPLitude]".
bool header_matches(std::string_view pattern, std::string_view header, int* suffix = nullptr);

// Parameters that a real instrument accepts in place of numbers.
bool is_keyword(std::string_view param, std::string_view pattern);  // "INFinity" ~ "INF"

// --- framing -------------------------------------------------------------------------------
// Accumulates bytes and yields complete '\n'-terminated lines ('\r' stripped). A line longer
// than max_line is discarded and counted, so garbage cannot grow memory without bound.
class LineAssembler {
 public:
  explicit LineAssembler(std::size_t max_line = 4096) : max_line_(max_line) {}
  void feed(std::string_view bytes);
  std::optional<std::string> next_line();
  void clear() {
    partial_.clear();
    lines_.clear();
  }
  [[nodiscard]] std::size_t overflows() const { return overflows_; }
  [[nodiscard]] bool has_partial() const { return !partial_.empty(); }

 private:
  std::size_t max_line_;
  std::string partial_;
  std::vector<std::string> lines_;
  std::size_t head_ = 0;
  std::size_t overflows_ = 0;
  bool discarding_ = false;
};

}  // namespace rheovane::protocols::scpi
