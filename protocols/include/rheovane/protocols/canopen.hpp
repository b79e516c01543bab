#pragma once
// CANopen (CiA 301) and the encoder profile (CiA 406), pure: CAN frames in, messages out.
// NMT, heartbeat, SYNC, EMCY, SDO expedited upload/download/abort, TPDO position decode, the
// 16-byte Linux struct can_frame layout, and 32-bit (or total-range) position wrap-around
// turned into a continuous count. Facts and sources: ../shared/reference/protocols.md sec. 2.1.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace rheovane::protocols::canopen {

struct CanFrame {
  std::uint32_t id = 0;  // 11-bit identifier (COB-ID)
  std::uint8_t dlc = 0;
  std::array<std::uint8_t, 8> data{};
  bool rtr = false;
  bool operator==(const CanFrame&) const = default;
};

// linux/can.h struct can_frame: u32 can_id (host order; bit 31 EFF, 30 RTR, 29 ERR), u8 len,
// u8 pad, res0, res1, u8 data[8] = 16 bytes. Both the SocketCAN socket and the datagram
// stand-in carry exactly these bytes.
constexpr std::size_t wire_size = 16;
std::array<std::uint8_t, wire_size> to_wire(const CanFrame& f);
// nullopt for a wrong size, an extended or error frame, or len > 8.
std::optional<CanFrame> from_wire(std::span<const std::uint8_t> bytes);

namespace cob {
constexpr std::uint32_t nmt = 0x000;
constexpr std::uint32_t sync = 0x080;
constexpr std::uint32_t emcy = 0x080;  // + node
constexpr std::uint32_t tpdo1 = 0x180, tpdo2 = 0x280, tpdo3 = 0x380, tpdo4 = 0x480;
constexpr std::uint32_t sdo_tx = 0x580;  // server -> client, + node
constexpr std::uint32_t sdo_rx = 0x600;  // client -> server, + node
constexpr std::uint32_t heartbeat = 0x700;
}  // namespace cob

enum class NmtCommand : std::uint8_t {
  start = 0x01,
  stop = 0x02,
  pre_operational = 0x80,
  reset_node = 0x81,
  reset_communication = 0x82,
};
enum class NmtState : std::uint8_t { boot_up = 0x00, stopped = 0x04, operational = 0x05, pre_operational = 0x7F };
std::string to_string(NmtState s);

CanFrame make_nmt(NmtCommand c, std::uint8_t node);  // node 0: all nodes
struct Nmt {
  NmtCommand command;
  std::uint8_t node;
};
std::optional<Nmt> parse_nmt(const CanFrame& f);

CanFrame make_heartbeat(std::uint8_t node, NmtState s);
// The state when f is node's heartbeat (or boot-up message).
std::optional<NmtState> parse_heartbeat(const CanFrame& f, std::uint8_t node);

CanFrame make_sync(std::optional<std::uint8_t> counter = std::nullopt);
bool is_sync(const CanFrame& f);

struct Emcy {
  std::uint16_t code = 0;
  std::uint8_t error_register = 0;
  std::array<std::uint8_t, 5> vendor{};
};
CanFrame make_emcy(std::uint8_t node, const Emcy& e);
std::optional<Emcy> parse_emcy(const CanFrame& f, std::uint8_t node);

// --- SDO expedited -------------------------------------------------------------------------
struct ObjectAddress {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  bool operator==(const ObjectAddress&) const = default;
};
namespace sdo_abort {
constexpr std::uint32_t toggle = 0x05030000;
constexpr std::uint32_t timeout = 0x05040000;
constexpr std::uint32_t unknown_command = 0x05040001;
constexpr std::uint32_t unsupported_access = 0x06010000;
constexpr std::uint32_t write_only = 0x06010001;
constexpr std::uint32_t read_only = 0x06010002;
constexpr std::uint32_t no_object = 0x06020000;
constexpr std::uint32_t not_mappable = 0x06040041;
constexpr std::uint32_t length_mismatch = 0x06070010;
constexpr std::uint32_t no_subindex = 0x06090011;
constexpr std::uint32_t value_out_of_range = 0x06090030;
constexpr std::uint32_t general = 0x08000000;
constexpr std::uint32_t wrong_state = 0x08000022;
}  // namespace sdo_abort
std::string describe_abort(std::uint32_t code);

// Client (master) side.
CanFrame make_sdo_upload_request(std::uint8_t node, ObjectAddress a);
// size 1, 2 or 4 bytes (throws std::invalid_argument otherwise).
CanFrame make_sdo_download_request(std::uint8_t node, ObjectAddress a, std::uint32_t value, std::uint8_t size);
struct SdoResponse {
  enum class Kind { upload, download_ack, abort, unsupported } kind = Kind::unsupported;
  ObjectAddress address;
  std::uint32_t value = 0;  // upload: the value; abort: the abort code
  std::uint8_t size = 0;    // upload: bytes (1..4; 4 when the size is not indicated)
};
std::optional<SdoResponse> parse_sdo_response(const CanFrame& f, std::uint8_t node);

// Server (device) side.
struct SdoRequest {
  enum class Kind { upload, download, abort, unsupported } kind = Kind::unsupported;
  ObjectAddress address;
  std::uint32_t value = 0;
  std::uint8_t size = 0;  // download: 1..4 (4 when not indicated)
};
std::optional<SdoRequest> parse_sdo_request(const CanFrame& f, std::uint8_t node);
CanFrame make_sdo_upload_response(std::uint8_t node, ObjectAddress a, std::uint32_t value, std::uint8_t size);
CanFrame make_sdo_download_response(std::uint8_t node, ObjectAddress a);
CanFrame make_sdo_abort(std::uint8_t node, ObjectAddress a, std::uint32_t code, bool from_server);

// --- CiA 406 encoder -----------------------------------------------------------------------
namespace object {
constexpr std::uint16_t device_type = 0x1000;
constexpr std::uint16_t heartbeat_producer_ms = 0x1017;
constexpr std::uint16_t tpdo1_communication = 0x1800;  // :01 COB-ID, :02 type, :03 inhibit, :05 event timer
constexpr std::uint16_t tpdo1_mapping = 0x1A00;
constexpr std::uint16_t operating_parameters = 0x6000;
constexpr std::uint16_t units_per_revolution = 0x6001;
constexpr std::uint16_t total_measuring_range = 0x6002;
constexpr std::uint16_t preset = 0x6003;
constexpr std::uint16_t position = 0x6004;
constexpr std::uint16_t cyclic_timer_ms = 0x6200;
constexpr std::uint16_t singleturn_resolution = 0x6501;  // physical steps per revolution (ro)
constexpr std::uint16_t number_of_revolutions = 0x6502;  // physical distinguishable revolutions (ro)
constexpr std::uint16_t identity = 0x1018;               // :01 vendor, :02 product, :03 revision, :04 serial
}  // namespace object
// 0x6000 bit 2: scaling function. Off (as encoders ship), the position counts 0x6501 steps
// per revolution and 0x6001/0x6002 are not applied; on, it counts 0x6001 units per revolution
// and wraps at 0x6002.
constexpr std::uint32_t operating_scaling_bit = 0x04;
constexpr std::uint16_t profile_406 = 0x0196;
constexpr std::uint32_t cob_id_invalid = 0x80000000u;  // bit 31 of 1800:01
constexpr std::uint32_t cob_id_no_rtr = 0x40000000u;   // bit 30
// 1800:02 transmission types (CiA 301): 254 is event-driven, manufacturer-specific (what
// triggers it is the vendor's choice: some encoders send only on a change of position); 255
// is event-driven as the device profile says: for CiA 406, cyclic on the event timer.
constexpr std::uint8_t transmission_event_manufacturer = 254;
constexpr std::uint8_t transmission_event_profile = 255;
// Mapping entry: index<<16 | sub<<8 | bit length (0x60040020 for the 32-bit position).
constexpr std::uint32_t mapping_entry(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) {
  return (std::uint32_t{index} << 16) | (std::uint32_t{sub} << 8) | bits;
}
CanFrame make_position_tpdo(std::uint8_t node, std::uint32_t position);
// Position from node's TPDO1 (DLC >= 4; extra vendor status bytes are ignored).
std::optional<std::uint32_t> parse_position_tpdo(const CanFrame& f, std::uint8_t node);

// Turns a wrapping position register into a continuous count. The register wraps at
// total_range (0x6002; 2^32 when the device counts the full 32 bits). Steps larger than half
// the range are taken as wrap-arounds, so the position must be sampled at least twice per
// half range of travel.
class PositionUnwrapper {
 public:
  explicit PositionUnwrapper(std::uint64_t total_range = std::uint64_t{1} << 32) : range_(total_range) {}
  std::int64_t update(std::uint32_t raw);
  void reset() { started_ = false; }
  [[nodiscard]] std::uint64_t range() const { return range_; }

 private:
  std::uint64_t range_;
  bool started_ = false;
  std::uint32_t last_ = 0;
  std::int64_t total_ = 0;
};

}  // namespace rheovane::protocols::canopen
