// optoNCDT ILD1402 codec: the published vector, mm conversion both ways, error codes, the
// stream decoder's resync after lost and corrupted bytes, command and reply frames.
#include <gtest/gtest.h>

#include <cmath>

#include "rheovane/protocols/optoncdt.hpp"

namespace o = rheovane::protocols::optoncdt;

TEST(OptoNcdtValues, PublishedVector) {
  // ThirteenLtda drivers-range_sensor_micro_epsilon test/test_laser.cpp
  std::vector<std::uint16_t> out;
  o::StreamDecoder d;
  const std::uint8_t bytes[] = {0xD7, 0x38};
  ASSERT_EQ(d.feed(bytes, out), 1u);
  EXPECT_EQ(out[0], 11192);
  EXPECT_NEAR(o::value_to_mm(11192, 1.0), 0.68744868, 1e-8);
  EXPECT_NEAR(o::value_to_mm(11192, 50.0), 0.68744868 * 50.0, 1e-6);
}

TEST(OptoNcdtValues, ManualReferencePoints) {
  // ILD1700 manual p.58 / ILD1402 fig. 16: 161 -> SMR, 8184 -> midrange, 16207 -> EMR.
  EXPECT_NEAR(o::value_to_mm(161, 10.0), 0.0, 0.001);
  EXPECT_NEAR(o::value_to_mm(8184, 10.0), 5.0, 0.001);
  EXPECT_NEAR(o::value_to_mm(16207, 10.0), 10.0, 0.001);
}

TEST(OptoNcdtValues, InverseRoundTripsAndRefusesOutOfRange) {
  for (int d : {0, 161, 8184, 11192, 16207, 16369}) {
    auto back = o::mm_to_value(o::value_to_mm(static_cast<std::uint16_t>(d), 10.0), 10.0);
    ASSERT_TRUE(back);
    EXPECT_EQ(*back, d);
  }
  EXPECT_FALSE(o::mm_to_value(10.3, 10.0));   // would be >= 16370: an error code
  EXPECT_FALSE(o::mm_to_value(-0.2, 10.0));
  EXPECT_FALSE(o::mm_to_value(std::nan(""), 10.0));
  auto f = o::DataFormat::ild1401();
  auto d12 = o::mm_to_value(5.0, 10.0, f);
  ASSERT_TRUE(d12);
  EXPECT_LT(*d12, 4096);  // D13 = D12 = 0 in ILD1401 mode
  EXPECT_NEAR(o::value_to_mm(*d12, 10.0, f), 5.0, 10.0 * 1.02 / 4092);
}

TEST(OptoNcdtValues, ErrorCodes) {
  EXPECT_TRUE(o::is_error(16370));
  EXPECT_TRUE(o::is_error(16380));
  EXPECT_FALSE(o::is_error(16369));
  EXPECT_EQ(o::describe_error(16374), "object too far (beyond EMR)");
  EXPECT_EQ(o::describe_error(16371), "error code 16371");
  auto b = o::encode_value(16370);
  std::vector<std::uint16_t> out;
  o::StreamDecoder d;
  d.feed(b, out);
  EXPECT_EQ(out.at(0), 16370);
}

TEST(OptoNcdtStream, ResyncsAfterLostBytesWithoutWrongValues) {
  std::vector<std::uint8_t> s;
  for (int v : {100, 200, 300, 400, 500}) {
    auto b = o::encode_value(static_cast<std::uint16_t>(v));
    s.insert(s.end(), b.begin(), b.end());
  }
  s.erase(s.begin() + 3);  // L byte of 200 lost
  s.erase(s.begin() + 5);  // H byte of 400 lost (indices shifted by one)
  o::StreamDecoder d;
  std::vector<std::uint16_t> out;
  // Feed one byte at a time: chunk boundaries must not matter.
  for (std::uint8_t byte : s) d.feed(std::span<const std::uint8_t>(&byte, 1), out);
  EXPECT_EQ(out, (std::vector<std::uint16_t>{100, 300, 500}));
  EXPECT_EQ(d.resyncs(), 2u);
}

TEST(OptoNcdtStream, StartsMidValue) {
  auto b = o::encode_value(1234);
  const std::uint8_t bytes[] = {b[1], b[0], b[1]};  // joined after an H byte went by
  o::StreamDecoder d;
  std::vector<std::uint16_t> out;
  d.feed(bytes, out);
  EXPECT_EQ(out, std::vector<std::uint16_t>{1234});
}

TEST(OptoNcdtFrames, CommandWordsAsInTheManual) {
  auto f = o::encode_command({o::cmd::set_output_channel, {1}});
  const std::vector<std::uint8_t> want = {0x2B, 0x2B, 0x2B, 0x0D, 0x49, 0x4C, 0x44, 0x31,
                                          0x20, 0x90, 0x00, 0x03, 0x00, 0x00, 0x00, 0x01};
  EXPECT_EQ(f, want);
  auto on = o::encode_command({o::cmd::dat_out_on, {}});
  EXPECT_EQ(std::vector<std::uint8_t>(on.begin() + 8, on.end()), (std::vector<std::uint8_t>{0x20, 0x77, 0x00, 0x02}));
}

TEST(OptoNcdtFrames, DeviceParsesCommandsAmidNoise) {
  o::CommandParser p;
  std::vector<std::uint8_t> bytes = {0x00, '+', 0x13};
  auto f = o::encode_command({o::cmd::set_scanrate, {3}});
  bytes.insert(bytes.end(), f.begin(), f.end());
  bytes.insert(bytes.end(), {'-', '-', '-', 'R'});
  std::vector<o::CommandFrame> got;
  for (auto b : bytes)
    if (auto c = p.feed(b)) got.push_back(*c);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].command, o::cmd::set_scanrate);
  EXPECT_EQ(got[0].params, std::vector<std::uint32_t>{3});
  EXPECT_EQ(got[1].command, o::cmd::protocol_query);
}

TEST(OptoNcdtFrames, ReplyRoundTripSkippingStreamAndBootText) {
  auto r = o::encode_reply({o::cmd::dat_out_on, false, {}});
  const std::vector<std::uint8_t> want = {0x49, 0x4C, 0x44, 0x31, 0xA0, 0x77, 0x00, 0x02, 0x20, 0x20, 0x0D, 0x0A};
  EXPECT_EQ(r, want);  // 0xA0770002 as in the manual
  std::vector<std::uint8_t> bytes;
  for (int v : {8184, 9000}) {
    auto b = o::encode_value(static_cast<std::uint16_t>(v));
    bytes.insert(bytes.end(), b.begin(), b.end());
  }
  std::string boot = "\r\nCI1402 ready\r\n";
  bytes.insert(bytes.end(), boot.begin(), boot.end());
  std::string info = "ILD1402-10\r\nMR: 10\r\n";
  auto rep = o::encode_reply({o::cmd::get_info, false, {info.begin(), info.end()}});
  bytes.insert(bytes.end(), rep.begin(), rep.end());
  o::ReplyParser p;
  std::optional<o::Reply> got;
  for (auto b : bytes)
    if (auto x = p.feed(b)) got = x;
  ASSERT_TRUE(got);
  EXPECT_TRUE(p.saw_boot_text());
  EXPECT_EQ(got->command, o::cmd::get_info);
  EXPECT_FALSE(got->error);
  EXPECT_EQ(got->data.size() % 4, 0u);
  EXPECT_EQ(*o::info_measuring_range_mm(got->data), 10.0);
  auto err = o::encode_reply({o::cmd::set_scanrate, true, {}});
  o::ReplyParser q;
  std::optional<o::Reply> e;
  for (auto b : err)
    if (auto x = q.feed(b)) e = x;
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->error);
  EXPECT_EQ(e->command, o::cmd::set_scanrate);
}

TEST(OptoNcdtFrames, RateAndBaudCodes) {
  EXPECT_EQ(*o::scan_rate_code(1500), 0u);
  EXPECT_EQ(*o::scan_rate_code(50), 4u);
  EXPECT_FALSE(o::scan_rate_code(2000));
  EXPECT_EQ(*o::baud_code(38400), 2u);
  EXPECT_EQ(*o::baud_from_code(0), 115200);
  EXPECT_FALSE(o::baud_from_code(7));
}
