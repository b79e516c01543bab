// CANopen / CiA 406 codec: NMT, heartbeat (the EAO trace of protocols.md), SYNC, EMCY, SDO
// expedited frames byte by byte, TPDO position, the 16-byte can_frame layout, unwrapping.
#include <gtest/gtest.h>

#include "rheovane/protocols/canopen.hpp"

namespace co = rheovane::protocols::canopen;

static std::vector<std::uint8_t> bytes(const co::CanFrame& f) { return {f.data.begin(), f.data.begin() + f.dlc}; }

TEST(CanopenNmt, EaoTrace) {
  // 70B:00 (boot-up), 70B:7F (pre-op), 000:01 0B (start node 11), 70B:05 (operational)
  co::CanFrame boot{0x70B, 1, {0x00}};
  EXPECT_EQ(*co::parse_heartbeat(boot, 11), co::NmtState::boot_up);
  EXPECT_EQ(*co::parse_heartbeat(co::CanFrame{0x70B, 1, {0x7F}}, 11), co::NmtState::pre_operational);
  auto start = co::make_nmt(co::NmtCommand::start, 11);
  EXPECT_EQ(start.id, 0x000u);
  EXPECT_EQ(bytes(start), (std::vector<std::uint8_t>{0x01, 0x0B}));
  auto parsed = co::parse_nmt(start);
  ASSERT_TRUE(parsed);
  EXPECT_EQ(parsed->command, co::NmtCommand::start);
  EXPECT_EQ(parsed->node, 11);
  EXPECT_EQ(co::make_heartbeat(11, co::NmtState::operational), (co::CanFrame{0x70B, 1, {0x05}}));
  EXPECT_FALSE(co::parse_heartbeat(boot, 12));  // another node's
  EXPECT_FALSE(co::parse_nmt(co::CanFrame{0x000, 2, {0x33, 0x01}}));
}

TEST(CanopenSync, PlainAndCounter) {
  EXPECT_EQ(co::make_sync().dlc, 0);
  EXPECT_TRUE(co::is_sync(co::make_sync(7)));
  EXPECT_FALSE(co::is_sync(co::CanFrame{0x081, 8}));  // EMCY of node 1
}

TEST(CanopenEmcy, RoundTrip) {
  co::Emcy e{0x8130, 0x11, {1, 2, 3, 4, 5}};
  auto f = co::make_emcy(5, e);
  EXPECT_EQ(f.id, 0x085u);
  EXPECT_EQ(bytes(f), (std::vector<std::uint8_t>{0x30, 0x81, 0x11, 1, 2, 3, 4, 5}));
  auto back = co::parse_emcy(f, 5);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->code, 0x8130);
  EXPECT_FALSE(co::parse_emcy(co::make_sync(), 0));
}

TEST(CanopenSdo, ExpeditedFramesByteByByte) {
  auto up = co::make_sdo_upload_request(1, {0x6001, 0});
  EXPECT_EQ(up.id, 0x601u);
  EXPECT_EQ(bytes(up), (std::vector<std::uint8_t>{0x40, 0x01, 0x60, 0x00, 0, 0, 0, 0}));
  auto dl = co::make_sdo_download_request(1, {0x1800, 5}, 2, 2);
  EXPECT_EQ(bytes(dl), (std::vector<std::uint8_t>{0x2B, 0x00, 0x18, 0x05, 0x02, 0x00, 0, 0}));
  EXPECT_EQ(co::make_sdo_download_request(1, {0x1A00, 0}, 0x1FF, 1).data[4], 0xFF);  // masked to 1 byte
  EXPECT_EQ(co::make_sdo_download_request(1, {0x1800, 1}, 0xC0000181, 4).data[0], 0x23);
  EXPECT_EQ(co::make_sdo_download_request(1, {0x1800, 1}, 0, 3).data[0], 0x27);
  EXPECT_THROW(co::make_sdo_download_request(1, {0, 0}, 0, 5), std::invalid_argument);
  for (auto [size, cs] : {std::pair{1, 0x4F}, {2, 0x4B}, {3, 0x47}, {4, 0x43}}) {
    auto r = co::make_sdo_upload_response(1, {0x6001, 0}, 0x12345678, static_cast<std::uint8_t>(size));
    EXPECT_EQ(r.id, 0x581u);
    EXPECT_EQ(r.data[0], cs);
    auto p = co::parse_sdo_response(r, 1);
    ASSERT_TRUE(p);
    EXPECT_EQ(p->kind, co::SdoResponse::Kind::upload);
    EXPECT_EQ(p->size, size);
    EXPECT_EQ(p->value, size == 4 ? 0x12345678u : 0x12345678u & ((1u << (8 * size)) - 1));
  }
  auto ack = co::parse_sdo_response(co::make_sdo_download_response(1, {0x1800, 5}), 1);
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->kind, co::SdoResponse::Kind::download_ack);
  EXPECT_EQ(ack->address, (co::ObjectAddress{0x1800, 5}));
  auto abort = co::make_sdo_abort(1, {0x2000, 0}, co::sdo_abort::no_object, true);
  EXPECT_EQ(bytes(abort), (std::vector<std::uint8_t>{0x80, 0x00, 0x20, 0x00, 0x00, 0x00, 0x02, 0x06}));
  auto pa = co::parse_sdo_response(abort, 1);
  ASSERT_TRUE(pa);
  EXPECT_EQ(pa->kind, co::SdoResponse::Kind::abort);
  EXPECT_EQ(co::describe_abort(pa->value), "object does not exist in the object dictionary");
  EXPECT_EQ(co::describe_abort(0x12345678), "abort code 0x12345678");
}

TEST(CanopenSdo, ServerSideParsesRequests) {
  auto r = co::parse_sdo_request(co::make_sdo_download_request(3, {0x1017, 0}, 100, 2), 3);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->kind, co::SdoRequest::Kind::download);
  EXPECT_EQ(r->value, 100u);
  EXPECT_EQ(r->size, 2);
  auto u = co::parse_sdo_request(co::make_sdo_upload_request(3, {0x6004, 0}), 3);
  ASSERT_TRUE(u);
  EXPECT_EQ(u->kind, co::SdoRequest::Kind::upload);
  EXPECT_FALSE(co::parse_sdo_request(co::make_sdo_upload_request(3, {0x6004, 0}), 4));
}

TEST(Cia406, MappingAndPositionPdo) {
  EXPECT_EQ(co::mapping_entry(co::object::position, 0, 32), 0x60040020u);
  auto f = co::make_position_tpdo(1, 0x01020304);
  EXPECT_EQ(f.id, 0x181u);
  EXPECT_EQ(bytes(f), (std::vector<std::uint8_t>{0x04, 0x03, 0x02, 0x01}));  // little-endian
  EXPECT_EQ(*co::parse_position_tpdo(f, 1), 0x01020304u);
  co::CanFrame with_status{0x181, 6, {0x04, 0x03, 0x02, 0x01, 0xAA, 0xBB}};  // vendor status appended
  EXPECT_EQ(*co::parse_position_tpdo(with_status, 1), 0x01020304u);
  EXPECT_FALSE(co::parse_position_tpdo(co::CanFrame{0x181, 3, {1, 2, 3}}, 1));
}

TEST(CanWire, SixteenByteCanFrameLayout) {
  co::CanFrame f{0x181, 4, {0xDE, 0xAD, 0xBE, 0xEF}};
  auto w = co::to_wire(f);
  EXPECT_EQ(w[0], 0x81);  // can_id little-endian (x86 host order)
  EXPECT_EQ(w[1], 0x01);
  EXPECT_EQ(w[4], 4);     // len
  EXPECT_EQ(w[8], 0xDE);  // data at offset 8
  auto back = co::from_wire(w);
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, f);
  auto eff = w;
  eff[3] = 0x80;  // extended frame flag
  EXPECT_FALSE(co::from_wire(eff));
  auto bad_len = w;
  bad_len[4] = 9;
  EXPECT_FALSE(co::from_wire(bad_len));
  EXPECT_FALSE(co::from_wire(std::span<const std::uint8_t>(w.data(), 15)));
}

TEST(Cia406, UnwrapsAt32BitsAndAtTheTotalRange) {
  co::PositionUnwrapper u;
  EXPECT_EQ(u.update(0xFFFFFFF0u), 0xFFFFFFF0LL);
  EXPECT_EQ(u.update(0x00000010u), 0x100000010LL);  // forward through the wrap
  EXPECT_EQ(u.update(0xFFFFFFF0u), 0xFFFFFFF0LL);   // and back
  co::PositionUnwrapper r(1u << 25);  // 8192 x 4096
  r.update((1u << 25) - 100);
  EXPECT_EQ(r.update(50), (1LL << 25) + 50);
  EXPECT_EQ(r.update(30), (1LL << 25) + 30);
}
