#pragma once
// Micro-Epsilon optoNCDT ILD1402 serial protocol (and the ILD1401 12-bit data mode), pure:
// the 2-byte binary value stream with resynchronisation after a lost byte, raw value <-> mm
// from the measuring range, the error codes sent in place of values, and the binary command
// frames ("+++\r" "ILD1" CMD|LEN data...) with their replies. Facts and their sources:
// ../shared/reference/protocols.md section 1; [U] items are parameters, not constants.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace rheovane::protocols::optoncdt {

// --- values --------------------------------------------------------------------------------
// Full-scale word and the first error code for the 14-bit (ILD1402) and 12-bit (ILD1401) words.
// The ILD1401 protocol's 12-bit words (D13 = D12 = 0) are scaled here as the 14-bit ones / 4:
// full scale 16368/4 = 4092, error codes 16370..16383 / 4 -> 4093..4095 [U: no ILD1401 manual
// found]. Only the virtual ILD1401-protocol sensor uses it: the driver refuses that protocol.
struct DataFormat {
  std::uint16_t full_scale = 16368;   // d at 102 % of MR above SMR - 1 %
  std::uint16_t first_error = 16370;  // values >= this are error codes
  std::uint16_t max_word = 16383;
  static DataFormat ild1402() { return {}; }
  static DataFormat ild1401() { return {4092, 4093, 4095}; }
};

enum class SensorError : std::uint16_t {
  no_object = 16370,
  too_close = 16372,
  too_far = 16374,
  cannot_evaluate = 16376,
  laser_off = 16378,
  trigger_too_fast = 16380,
};
// Text for an error code ("no object", "too close (below SMR)", ...); "error code N" otherwise.
std::string describe_error(std::uint16_t code);
inline bool is_error(std::uint16_t d, const DataFormat& f = {}) { return d >= f.first_error; }

// x[mm] from SMR = (d * 1.02 / full_scale - 0.01) * MR
double value_to_mm(std::uint16_t d, double measuring_range_mm, const DataFormat& f = {});
// Inverse; nullopt when x lies outside what the word can carry (the sensor would send an error).
std::optional<std::uint16_t> mm_to_value(double x_mm, double measuring_range_mm, const DataFormat& f = {});

// H = 1 D13..D7, L = 0 D6..D0.
std::array<std::uint8_t, 2> encode_value(std::uint16_t d);
// "  2099\r"-style ASCII value (5 digits, space padded, CR).
std::string encode_ascii_value(std::uint16_t d);

// Decodes the binary stream. A byte with bit 7 set starts a value; the next byte must have bit
// 7 clear. Anything else (a lost H or L byte) is skipped and counted, so one lost byte costs
// one value, not the alignment of the rest of the stream.
class StreamDecoder {
 public:
  // Appends decoded words to out; returns how many were appended.
  std::size_t feed(std::span<const std::uint8_t> bytes, std::vector<std::uint16_t>& out);
  [[nodiscard]] std::size_t resyncs() const { return resyncs_; }
  void reset() { have_high_ = false; }

 private:
  bool have_high_ = false;
  std::uint8_t high_ = 0;
  std::size_t resyncs_ = 0;
};

// --- command frames ------------------------------------------------------------------------
namespace cmd {
constexpr std::uint16_t get_info = 0x2049;
constexpr std::uint16_t get_settings = 0x204A;
constexpr std::uint16_t set_av = 0x207F;
constexpr std::uint16_t dat_out_off = 0x2076;
constexpr std::uint16_t dat_out_on = 0x2077;
constexpr std::uint16_t set_output_channel = 0x2090;  // 0 = 4-20 mA (default), 1 = RS422
constexpr std::uint16_t set_baudrate = 0x2080;
constexpr std::uint16_t set_scanrate = 0x2085;
constexpr std::uint16_t laser_off = 0x2086;
constexpr std::uint16_t laser_on = 0x2087;
constexpr std::uint16_t ascii_output = 0x2088;  // 0 = binary, 1 = ASCII
constexpr std::uint16_t output_mode = 0x20F4;
constexpr std::uint16_t output_time = 0x20F5;
constexpr std::uint16_t ext_input_mode = 0x20F8;
constexpr std::uint16_t set_default = 0x20F1;
constexpr std::uint16_t reset_boot = 0x20F0;
constexpr std::uint16_t protocol_query = 0x0000;  // pseudo-command for "---R"
}  // namespace cmd

constexpr std::uint32_t preamble = 0x2B2B2B0D;  // "+++\r"
constexpr std::uint32_t ild1 = 0x494C4431;      // "ILD1"
constexpr std::uint32_t reply_trailer = 0x20200D0A;  // "  \r\n"
constexpr std::uint16_t reply_flag = 0x8000;
constexpr std::uint16_t error_flag = 0x4000;  // error replies: CMD|0xC000, by analogy with ILD1401 [U]
inline constexpr std::string_view protocol_query_text = "---R";
inline constexpr std::string_view protocol_reply_ild1401 = "---14CI1";
inline constexpr std::string_view protocol_reply_ild1402 = "---14CI2";
inline constexpr std::string_view boot_marker = "CI140";  // in the text a sensor prints on boot

// Scan-rate and baud-rate codes of SET_SCANRATE / SET_BAUDRATE.
std::optional<std::uint32_t> scan_rate_code(double hz);
std::optional<double> scan_rate_hz(std::uint32_t code);
std::optional<std::uint32_t> baud_code(int baud);
std::optional<int> baud_from_code(std::uint32_t code);

struct CommandFrame {
  std::uint16_t command = 0;
  std::vector<std::uint32_t> params;
};
// "+++\r" "ILD1" (CMD<<16 | LEN) params..., LEN = 2 + params, big-endian words.
std::vector<std::uint8_t> encode_command(const CommandFrame& c);

struct Reply {
  std::uint16_t command = 0;  // without the reply/error flags
  bool error = false;
  std::vector<std::uint8_t> data;  // (LEN - 2) * 4 bytes
};
// "ILD1" (CMD|0x8000)<<16 | LEN, data (zero-padded to whole words), "  \r\n".
std::vector<std::uint8_t> encode_reply(const Reply& r);

// Device side: finds command frames (and "---R") in the incoming bytes.
class CommandParser {
 public:
  std::optional<CommandFrame> feed(std::uint8_t byte);
  [[nodiscard]] std::size_t skipped() const { return skipped_; }

 private:
  std::vector<std::uint8_t> buf_;
  std::size_t skipped_ = 0;
};

// Host side: finds replies in the incoming bytes, skipping stream data and boot text; notes the
// boot marker ("CI140") so a caller can wait for a reboot to finish.
class ReplyParser {
 public:
  std::optional<Reply> feed(std::uint8_t byte);
  [[nodiscard]] bool saw_boot_text() const { return boot_seen_; }
  [[nodiscard]] std::string protocol_reply() const { return protocol_; }
  void clear_flags() {
    boot_seen_ = false;
    protocol_.clear();
  }

 private:
  std::vector<std::uint8_t> buf_;
  std::string recent_;  // rolling window of ASCII for the boot marker and "---14CI2"
  bool boot_seen_ = false;
  std::string protocol_;
};

// GET_INFO data: "MR: 10" etc.; returns the measuring range in mm when present.
std::optional<double> info_measuring_range_mm(std::span<const std::uint8_t> data);
// GET_INFO data: "Scanrate: 1500Hz" (ILD1402 manual 8.2.3); the rate in Hz when present.
std::optional<double> info_scan_rate_hz(std::span<const std::uint8_t> data);

}  // namespace rheovane::protocols::optoncdt
