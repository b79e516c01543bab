// USBTMC: the bulk header codec (vectors built from the class spec's layout), and the SCPI
// drivers over UsbtmcLink against the virtual device at the bulk seam: the same
// FunctionGenerator conformance steps as on TCP, a withheld reply (timeout + INITIATE_CLEAR),
// and a missing USB device explained by LibusbBulkSeam.
#include <gtest/gtest.h>

#include "rheovane/drivers/usbtmc_link.hpp"
#include "rheovane/protocols/usbtmc.hpp"
#include "rheovane/sim/instruments/virtual_usbtmc.hpp"
#include "virtual_scpi_bench.hpp"

using namespace rheovane;
namespace tmc = rheovane::protocols::usbtmc;

TEST(UsbtmcCodec, DevDepMsgOutHeaderAndPadding) {
  const std::string cmd = "*IDN?\n";
  auto t = tmc::make_dev_dep_msg_out(1, {reinterpret_cast<const std::uint8_t*>(cmd.data()), cmd.size()});
  const std::vector<std::uint8_t> head = {0x01, 0x01, 0xFE, 0x00, 0x06, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00};
  EXPECT_EQ(std::vector<std::uint8_t>(t.begin(), t.begin() + 12), head);
  EXPECT_EQ(t.size(), 12u + 8u);  // 6 payload bytes padded to 8
  EXPECT_EQ(t[18], 0);
  EXPECT_EQ(t[19], 0);
  auto m = tmc::parse_transfer(t, tmc::Direction::bulk_out);
  ASSERT_TRUE(m);
  EXPECT_EQ(std::string(m->payload.begin(), m->payload.end()), cmd);
  EXPECT_TRUE(m->eom());
}

TEST(UsbtmcCodec, RequestDevDepMsgIn) {
  auto r = tmc::make_request_dev_dep_msg_in(0x7F, 1024, static_cast<std::uint8_t>('\n'));
  const std::array<std::uint8_t, 12> want = {0x02, 0x7F, 0x80, 0x00, 0x00, 0x04, 0x00, 0x00, 0x02, 0x0A, 0x00, 0x00};
  EXPECT_EQ(r, want);
  auto plain = tmc::make_request_dev_dep_msg_in(3, 64);
  EXPECT_EQ(plain[8], 0x00);
  auto h = tmc::parse_transfer(r, tmc::Direction::bulk_out);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->header.transfer_size, 1024u);
  EXPECT_TRUE(h->payload.empty());
}

TEST(UsbtmcCodec, RejectsBadHeaders) {
  auto t = tmc::make_dev_dep_msg_out(5, {});
  std::string why;
  auto bad_tag = t;
  bad_tag[2] = 0x00;
  EXPECT_FALSE(tmc::decode_header(bad_tag, &why));
  EXPECT_EQ(why, "bTagInverse does not match bTag");
  auto zero = tmc::encode_header({1, 0, 0, 1, 0});
  EXPECT_FALSE(tmc::decode_header(zero, &why));
  EXPECT_FALSE(tmc::decode_header(std::span<const std::uint8_t>(t.data(), 11), &why));
  auto in = tmc::make_dev_dep_msg_in(9, std::vector<std::uint8_t>{'1', '\n'});
  in[4] = 200;  // claims more payload than the transfer holds
  EXPECT_FALSE(tmc::parse_transfer(in, tmc::Direction::bulk_in, &why));
  EXPECT_EQ(why, "transfer shorter than its TransferSize");
}

TEST(UsbtmcCodec, ToleratesNonZeroReservedBytesAsLinuxDoes) {
  // Real devices fill the reserved bytes 3, 10 and 11 (and 9 on bulk-IN); the Linux driver
  // ignores them, and so must we, or every reply from such a device would be refused.
  auto in = tmc::make_dev_dep_msg_in(7, std::vector<std::uint8_t>{'4', '2', '\n'});
  in[3] = 0x11;
  in[9] = 0x0A;
  in[10] = 0xFF;
  in[11] = 0x80;
  auto m = tmc::parse_transfer(in, tmc::Direction::bulk_in);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->header.tag, 7);
  EXPECT_EQ(std::string(m->payload.begin(), m->payload.end()), "42\n");
}

TEST(UsbtmcCodec, CapabilitiesTermCharBit) {
  std::vector<std::uint8_t> r(tmc::capabilities_size, 0);
  r[0] = tmc::status::success;
  r[3] = 0x01;
  EXPECT_FALSE(tmc::parse_capabilities(r)->term_char());
  r[5] = 0x01;  // device capabilities bit 0
  auto c = tmc::parse_capabilities(r);
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->term_char());
  EXPECT_EQ(c->bcd_usbtmc, 0x0100);
  r[0] = tmc::status::failed;
  std::string why;
  EXPECT_FALSE(tmc::parse_capabilities(r, &why));
  EXPECT_EQ(why, "GET_CAPABILITIES status is not SUCCESS");
}

TEST(UsbtmcCodec, TagSequenceSkipsZero) {
  tmc::TagSequencer s;
  EXPECT_EQ(s.next(), 1);
  for (int i = 2; i <= 255; ++i) s.next();
  EXPECT_EQ(s.next(), 1);  // 255 -> 1, never 0
}

namespace {

// The driver's seam, served by the virtual device (what libusb does on hardware).
class VirtualSeam final : public drivers::UsbtmcBulkSeam {
 public:
  explicit VirtualSeam(sim::instruments::VirtualUsbtmcDevice& d) : d_(d) {}
  hal::Outcome open() override {
    open_ = true;
    return {};
  }
  void close() override { open_ = false; }
  bool is_open() const override { return open_; }
  hal::Status bulk_out(std::span<const std::uint8_t> b, drivers::Millis) override {
    return d_.bulk_out(b) ? hal::Status::ok : hal::Status::error;
  }
  hal::Status bulk_in(std::span<std::uint8_t> buf, std::size_t& n, drivers::Millis timeout) override {
    auto t = d_.bulk_in(buf.size());
    if (!t) {
      std::this_thread::sleep_for(std::min(timeout, drivers::Millis(20)));
      return hal::Status::timeout;
    }
    n = t->size();
    std::copy(t->begin(), t->end(), buf.begin());
    return hal::Status::ok;
  }
  hal::Status class_request(std::uint8_t r, std::uint16_t v, std::span<std::uint8_t> reply, std::size_t& n,
                            drivers::Millis) override {
    auto bytes = d_.class_request(r, v);
    n = std::min(bytes.size(), reply.size());
    std::copy_n(bytes.begin(), n, reply.begin());
    return hal::Status::ok;
  }
  hal::Status clear_halt_bulk_out(drivers::Millis) override {
    d_.clear_halt_bulk_out();
    return hal::Status::ok;
  }
  std::string endpoint() const override { return "usbtmc://0957:2807 (virtual seam)"; }
  std::string last_error() const override { return d_.last_error(); }

 private:
  sim::instruments::VirtualUsbtmcDevice& d_;
  bool open_ = false;
};

}  // namespace

TEST(UsbtmcDriver, FunctionGeneratorOverTheBulkSeam) {
  rheovane::testing::VirtualScpiBench bench;
  sim::instruments::VirtualUsbtmcDevice usb(*bench.fg);
  drivers::FunctionGeneratorConfig c;
  c.calibration = rheovane::testing::test_calibration();
  c.timing = rheovane::testing::fast_timing();
  // A small max transfer forces multi-transfer replies (EOM only on the last one).
  drivers::FunctionGenerator fg(c, std::make_unique<drivers::UsbtmcLink>(std::make_unique<VirtualSeam>(usb), 16));
  auto o = fg.init();
  ASSERT_TRUE(o.ok()) << o.message;
  EXPECT_EQ(fg.identity().model, "33522B");
  ASSERT_EQ(fg.set_sine(100.0, 0.02e-3), hal::Status::ok) << fg.last_error();
  EXPECT_NEAR(bench.rig->shaker_state().amplitude_m, 0.02e-3, 1e-12);
  hal::ShakerReadback rb;
  ASSERT_EQ(fg.readback(rb), hal::Status::ok) << fg.last_error();
  EXPECT_TRUE(rb.output_on);
  EXPECT_TRUE(fg.safe_off().ok()) << fg.last_error();
}

TEST(UsbtmcDriver, InstrumentErrorReachesTheOutcomeWithTheUsbEndpoint) {
  rheovane::testing::VirtualScpiBench bench;
  sim::instruments::VirtualUsbtmcDevice usb(*bench.fg);
  drivers::FunctionGeneratorConfig c;
  c.calibration = rheovane::testing::test_calibration();
  c.timing = rheovane::testing::fast_timing();
  drivers::FunctionGenerator fg(c, std::make_unique<drivers::UsbtmcLink>(std::make_unique<VirtualSeam>(usb)));
  ASSERT_TRUE(fg.init().ok()) << fg.last_error();
  bench.fg->inject_error("[SOURce#]:FREQuency", -221, "Settings conflict");
  const hal::Outcome o = fg.set_sine(100.0, 0.02e-3);
  EXPECT_EQ(o, hal::Status::error);
  for (const char* part : {"shaker generator (Keysight 33500B) at usbtmc://0957:2807", "set sine 100 Hz, 0.02 mm",
                           "command ':SOUR1:FREQ 100'", "[-221,\"Settings conflict\"]"})
    EXPECT_NE(o.message.find(part), std::string::npos) << "wanted: " << part << "\ngot: " << o;
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
}

TEST(UsbtmcDriver, LateReplyIsAbortedAndNeverAnswersTheNextQuery) {
  rheovane::testing::VirtualScpiBench bench;
  sim::instruments::VirtualUsbtmcDevice usb(*bench.fg);
  drivers::ScpiSession s("shaker generator", std::make_unique<drivers::UsbtmcLink>(std::make_unique<VirtualSeam>(usb)),
                         rheovane::testing::fast_timing());
  usb.withhold_responses(1);
  std::string reply;
  EXPECT_EQ(s.query("*IDN?", reply), hal::Status::timeout);
  EXPECT_NE(s.last_error().find("*IDN?"), std::string::npos) << s.last_error();
  EXPECT_EQ(usb.aborts(), 1);  // INITIATE_ABORT_BULK_IN with the request's bTag
  int clears_before = usb.clears();
  EXPECT_EQ(s.query("SYST:ERR?", reply), hal::Status::ok) << s.last_error();
  EXPECT_EQ(reply, "+0,\"No error\"");  // not the stale *IDN? answer
  EXPECT_GT(usb.clears(), clears_before);  // and INITIATE_CLEAR went out on the reconnect
}

TEST(UsbtmcDriver, MissingDeviceIsExplained) {
  drivers::LibusbBulkSeam seam(0x0957, 0x2807);
  auto o = seam.open();
  EXPECT_FALSE(o.ok());  // no 33500B on a build machine
  EXPECT_TRUE(o.message.find("0957:2807") != std::string::npos || o.message.find("libusb_init") != std::string::npos)
      << o.message;
}

TEST(UsbtmcDriver, ClearDrainsBulkInAndClearsTheHaltOnBulkOut) {
  // As usbtmc_ioctl_clear: a reply left in the device's FIFO keeps CHECK_CLEAR_STATUS PENDING
  // (bmClear bit 0) until the host reads it, and bulk-OUT stays halted until CLEAR_FEATURE.
  rheovane::testing::VirtualScpiBench bench;
  sim::instruments::VirtualUsbtmcDevice usb(*bench.fg);
  drivers::UsbtmcLink link(std::make_unique<VirtualSeam>(usb));
  ASSERT_TRUE(link.connect(drivers::deadline_in(drivers::Millis(100))).ok());
  ASSERT_EQ(link.send("*IDN?", drivers::deadline_in(drivers::Millis(100))), hal::Status::ok) << link.last_error();
  // The reply is queued and never read: a clear now has to empty it.
  ASSERT_EQ(link.clear(), hal::Status::ok) << link.last_error();
  EXPECT_FALSE(usb.bulk_out_halted());
  EXPECT_EQ(usb.halt_clears(), 1);
  ASSERT_EQ(link.send("SYST:ERR?", drivers::deadline_in(drivers::Millis(200))), hal::Status::ok) << link.last_error();
  std::string reply;
  ASSERT_EQ(link.receive(reply, drivers::deadline_in(drivers::Millis(500))), hal::Status::ok) << link.last_error();
  EXPECT_EQ(reply, "+0,\"No error\"");  // not the *IDN? answer the clear dropped
}

TEST(UsbtmcDriver, SafeOffAfterALateReplyStillReachesTheGenerator) {
  // A timed-out query makes the next exchange clear first; a clear that left bulk-OUT halted
  // would make safe_off fail ("switch the amplifier off by hand").
  rheovane::testing::VirtualScpiBench bench;
  sim::instruments::VirtualUsbtmcDevice usb(*bench.fg);
  drivers::FunctionGeneratorConfig c;
  c.calibration = rheovane::testing::test_calibration();
  c.timing = rheovane::testing::fast_timing();
  drivers::FunctionGenerator fg(c, std::make_unique<drivers::UsbtmcLink>(std::make_unique<VirtualSeam>(usb)));
  ASSERT_TRUE(fg.init().ok()) << fg.last_error();
  ASSERT_EQ(fg.set_sine(100.0, 0.02e-3), hal::Status::ok) << fg.last_error();
  usb.withhold_responses(1);
  hal::ShakerReadback rb;
  EXPECT_NE(fg.readback(rb), hal::Status::ok);
  const hal::Outcome off = fg.safe_off();
  EXPECT_TRUE(off.ok()) << off.message;
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
  EXPECT_FALSE(usb.bulk_out_halted());
}

TEST(UsbtmcDriver, TermCharOnlyWhenTheDeviceOffersIt) {
  rheovane::testing::VirtualScpiBench bench;
  for (std::uint8_t caps : {std::uint8_t{0x00}, std::uint8_t{0x01}}) {
    sim::instruments::VirtualUsbtmcDevice usb(*bench.fg, {.device_capabilities = caps});
    auto owned = std::make_unique<drivers::UsbtmcLink>(std::make_unique<VirtualSeam>(usb));
    drivers::UsbtmcLink& link = *owned;
    drivers::ScpiSession s("shaker generator", std::move(owned), rheovane::testing::fast_timing());
    std::string reply;
    ASSERT_EQ(s.query("*IDN?", reply), hal::Status::ok) << "caps " << int(caps) << ": " << s.last_error();
    EXPECT_NE(reply.find("33522B"), std::string::npos) << reply;
    ASSERT_TRUE(link.capabilities());
    EXPECT_EQ(link.uses_term_char(), caps == 0x01);
    EXPECT_EQ((usb.last_request_attributes() & tmc::attr_term_char_enabled) != 0, caps == 0x01);
  }
}
