// SCPI codec: number round-trips, reply parsing (IDN, SYST:ERR?, APPL?), program parsing
// with the compound-header rule, header pattern matching, line framing.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "rheovane/protocols/scpi.hpp"

namespace scpi = rheovane::protocols::scpi;

TEST(ScpiNumbers, FormatRoundTripsExactly) {
  for (double v : {5000.0, 0.0125, 1.5e-5, 3.0, 123456.789, 1.0 / 3.0, 2.0e-3, 700.0}) {
    auto text = scpi::format_number(v);
    auto back = scpi::parse_number(text);
    ASSERT_TRUE(back) << text;
    EXPECT_EQ(*back, v) << text;
  }
  EXPECT_EQ(scpi::format_number(5000.0), "5000");
}

TEST(ScpiNumbers, RefusesNonFinite) {
  EXPECT_THROW(scpi::format_number(std::nan("")), std::invalid_argument);
  EXPECT_THROW(scpi::format_number(std::numeric_limits<double>::infinity()), std::invalid_argument);
}

TEST(ScpiNumbers, ParsesNr1Nr2Nr3AndUnits) {
  EXPECT_EQ(*scpi::parse_number("+5.000000000000000E+03"), 5000.0);
  EXPECT_EQ(*scpi::parse_number(" -2.5E+00\r"), -2.5);
  EXPECT_EQ(*scpi::parse_number("42"), 42.0);
  EXPECT_EQ(*scpi::parse_number("3.000V", "V"), 3.0);
  EXPECT_FALSE(scpi::parse_number("3.000V"));
  EXPECT_FALSE(scpi::parse_number("inf"));
  EXPECT_FALSE(scpi::parse_number("nan"));
  EXPECT_FALSE(scpi::parse_number(""));
  EXPECT_FALSE(scpi::parse_number("1.0.0x"));
  EXPECT_EQ(*scpi::parse_number(scpi::format_nr3(9.9e37)), 9.9e37);
}

TEST(ScpiReplies, ErrorQueue) {
  auto none = scpi::parse_error("+0,\"No error\"");
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->is_error());
  auto e = scpi::parse_error("-222,\"Data out of range;value clipped to upper limit\"");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->code, -222);
  EXPECT_EQ(e->message, "Data out of range;value clipped to upper limit");
  EXPECT_FALSE(scpi::parse_error("garbage"));
  EXPECT_FALSE(scpi::parse_error("-222,no quotes"));
  EXPECT_EQ(scpi::format_error({0, "No error"}), "+0,\"No error\"");
  EXPECT_EQ(scpi::format_error({-113, "Undefined header"}), "-113,\"Undefined header\"");
}

TEST(ScpiReplies, Identity) {
  auto id = scpi::parse_idn("Agilent Technologies,33522B,MY52300000,4.00-1.19-2.00-58-00\n");
  ASSERT_TRUE(id);
  EXPECT_EQ(id->manufacturer, "Agilent Technologies");
  EXPECT_EQ(id->model, "33522B");
  EXPECT_EQ(id->firmware, "4.00-1.19-2.00-58-00");
  EXPECT_FALSE(scpi::parse_idn("RIGOL,DP832"));
  EXPECT_EQ(scpi::format_idn(*id), "Agilent Technologies,33522B,MY52300000,4.00-1.19-2.00-58-00");
}

TEST(ScpiReplies, ApplyReadbackFromThe33220AManual) {
  auto a = scpi::parse_apply("\"SIN +5.0E+03,+3.0E+00,-2.5E+00\"");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->function, "SIN");
  EXPECT_EQ(a->frequency_hz, 5000.0);
  EXPECT_EQ(a->amplitude, 3.0);
  EXPECT_EQ(a->offset_v, -2.5);
  auto again = scpi::parse_apply(scpi::format_apply(*a));
  ASSERT_TRUE(again);
  EXPECT_EQ(again->frequency_hz, 5000.0);
  EXPECT_FALSE(scpi::parse_apply("\"SIN 5,3\""));
  EXPECT_FALSE(scpi::parse_apply("SIN"));
}

TEST(ScpiProgram, CompoundHeaderRuleAndCommonCommands) {
  auto p = scpi::parse_program("SOUR1:FREQ 5;VOLT 2;*OPC?;:OUTP1 ON");
  ASSERT_TRUE(p);
  ASSERT_EQ(p->size(), 4u);
  EXPECT_EQ((*p)[0].header, "SOUR1:FREQ");
  EXPECT_EQ((*p)[1].header, "SOUR1:VOLT");  // relative to SOUR1
  EXPECT_EQ((*p)[2].header, "*OPC");
  EXPECT_TRUE((*p)[2].query);
  EXPECT_EQ((*p)[3].header, "OUTP1");
  EXPECT_EQ((*p)[3].params, std::vector<std::string>{"ON"});
}

TEST(ScpiProgram, ParametersAndErrors) {
  auto p = scpi::parse_program(":APPL:SIN 5.0E+3, 3.0 ,-2.5");
  ASSERT_TRUE(p);
  EXPECT_EQ((*p)[0].header, "APPL:SIN");
  EXPECT_EQ((*p)[0].params, (std::vector<std::string>{"5.0E+3", "3.0", "-2.5"}));
  auto q = scpi::parse_program("DISP:TEXT \"a;b,c\"");
  ASSERT_TRUE(q);
  ASSERT_EQ(q->size(), 1u);
  EXPECT_EQ((*q)[0].params[0], "\"a;b,c\"");
  EXPECT_FALSE(scpi::parse_program("FREQ 5,"));
  EXPECT_FALSE(scpi::parse_program("DISP:TEXT \"open"));
  EXPECT_FALSE(scpi::parse_program("FR$Q 5"));
  EXPECT_FALSE(scpi::parse_program("SOUR::FREQ 5"));
}

TEST(ScpiPattern, ShortLongOptionalAndSuffix) {
  const char* volt = "[SOURce#]:VOLTage[:LEVel][:IMMediate][:AMPLitude]";
  int suffix = -1;
  EXPECT_TRUE(scpi::header_matches(volt, "VOLT", &suffix));
  EXPECT_EQ(suffix, 0);
  EXPECT_TRUE(scpi::header_matches(volt, "SOURCE2:VOLTAGE:LEV:IMM:AMPL", &suffix));
  EXPECT_EQ(suffix, 2);
  EXPECT_TRUE(scpi::header_matches(volt, "SOUR1:VOLT", &suffix));
  EXPECT_EQ(suffix, 1);
  EXPECT_FALSE(scpi::header_matches(volt, "VOLT:OFFS"));
  EXPECT_FALSE(scpi::header_matches(volt, "VOLTA"));  // neither short nor long form
  EXPECT_FALSE(scpi::header_matches("OUTPut[:STATe]", "OUTP1"));  // no '#': no suffix allowed
  EXPECT_TRUE(scpi::header_matches("SYSTem:ERRor[:NEXT]", "SYST:ERR"));
  EXPECT_FALSE(scpi::header_matches(volt, "SOUR2444444444444:VOLT"));  // fuzz_scpi found an int overflow here
  EXPECT_TRUE(scpi::is_keyword("INFINITY", "INFinity"));
  EXPECT_TRUE(scpi::is_keyword("inf", "INFinity"));
  EXPECT_FALSE(scpi::is_keyword("INFI", "INFinity"));
}

TEST(ScpiFraming, LinesCrLfAndOverflow) {
  scpi::LineAssembler a(5);
  a.feed("+0,\"No");
  EXPECT_FALSE(a.next_line());
  a.feed("\"\r\nok\n");
  EXPECT_EQ(a.overflows(), 1u);  // first line is 7 chars > 5: discarded, never returned
  EXPECT_EQ(a.next_line().value_or("<none>"), "ok");
  EXPECT_FALSE(a.next_line());
  a.feed("1\r\n2\n");
  EXPECT_EQ(a.next_line().value_or("<none>"), "1");
  EXPECT_EQ(a.next_line().value_or("<none>"), "2");
}
