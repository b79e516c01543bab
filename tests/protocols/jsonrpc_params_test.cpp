// The parameter helpers' messages: which parameter, what was wrong, the range and the unit.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "jsonrpc_test_support.hpp"

namespace rheovane::jsonrpc::testing {
namespace {

// The RpcError a helper throws, checked to be invalid_params.
template <class F>
RpcError thrown_by(F&& f) {
  try {
    f();
  } catch (const RpcError& e) {
    EXPECT_EQ(e.code(), code::invalid_params);
    return e;
  }
  ADD_FAILURE() << "no RpcError thrown";
  return RpcError(0, "none");
}

TEST(JsonRpcParams, RequireNumberReturnsAValueInRange) {
  EXPECT_DOUBLE_EQ(require_number(json{{"amplitude_mm", 0.05}}, "amplitude_mm", 0.001, 0.2), 0.05);
  EXPECT_DOUBLE_EQ(require_number(json{{"amplitude_mm", 0.2}}, "amplitude_mm", 0.001, 0.2), 0.2);
  EXPECT_DOUBLE_EQ(require_number(json{{"n", 3}}, "n", 0, 10), 3.0);
}

TEST(JsonRpcParams, OutOfRangeNamesParameterValueRangeAndUnit) {
  const auto e = thrown_by([] { require_number(json{{"amplitude_mm", 5}}, "amplitude_mm", 0.001, 0.2); });
  EXPECT_STREQ(e.what(), "invalid parameter 'amplitude_mm': 5 is outside the allowed range [0.001, 0.2] mm");
  EXPECT_EQ(e.data().at("parameter"), "amplitude_mm");
  EXPECT_EQ(e.data().at("value"), 5.0);
  EXPECT_EQ(e.data().at("min"), 0.001);
  EXPECT_EQ(e.data().at("max"), 0.2);
  EXPECT_EQ(e.data().at("unit"), "mm");
}

TEST(JsonRpcParams, WithoutAKnownUnitOnlyTheRangeIsGiven) {
  const auto e = thrown_by([] { require_number(json{{"gamma", -1.5}}, "gamma", 0, 8); });
  EXPECT_STREQ(e.what(), "invalid parameter 'gamma': -1.5 is outside the allowed range [0, 8]");
}

TEST(JsonRpcParams, UnitsComeFromTheNameSuffix) {
  EXPECT_EQ(unit_from_parameter_name("frequency_hz"), "Hz");
  EXPECT_EQ(unit_from_parameter_name("dwell_s"), "s");
  EXPECT_EQ(unit_from_parameter_name("settle_ms"), "ms");
  EXPECT_EQ(unit_from_parameter_name("drive_v"), "V");
  EXPECT_EQ(unit_from_parameter_name("amplitude_mm"), "mm");
  EXPECT_EQ(unit_from_parameter_name("gamma"), "");
  EXPECT_EQ(unit_from_parameter_name("_s"), "") << "a bare suffix is not a name";
}

TEST(JsonRpcParams, MissingSaysWhatIsExpected) {
  const auto e = thrown_by([] { require_number(json::object(), "amplitude_mm", 0.001, 0.2); });
  EXPECT_STREQ(e.what(), "missing required parameter 'amplitude_mm' (a number in [0.001, 0.2] mm)");
  const auto null_value = thrown_by([] { require_number(json{{"amplitude_mm", nullptr}}, "amplitude_mm", 0.001, 0.2); });
  EXPECT_STREQ(null_value.what(), e.what());
}

TEST(JsonRpcParams, WrongTypeSaysWhatWasGiven) {
  const auto e = thrown_by([] { require_number(json{{"amplitude_mm", "0.1"}}, "amplitude_mm", 0.001, 0.2); });
  EXPECT_STREQ(e.what(), "invalid parameter 'amplitude_mm': expected a number in [0.001, 0.2] mm, got a string (\"0.1\")");
  const auto b = thrown_by([] { require_number(json{{"amplitude_mm", true}}, "amplitude_mm", 0.001, 0.2); });
  EXPECT_STREQ(b.what(), "invalid parameter 'amplitude_mm': expected a number in [0.001, 0.2] mm, got a boolean (true)");
}

TEST(JsonRpcParams, NanAndInfinityAreRejected) {
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    const auto e = thrown_by([&] { require_number(json{{"f_hz", bad}}, "f_hz", -1e308, 1e308); });
    EXPECT_NE(std::string(e.what()).find("not a finite number"), std::string::npos) << e.what();
  }
}

TEST(JsonRpcParams, PositionalParamsAreRefusedWithAHint) {
  const auto e = thrown_by([] { require_number(json::array({0.1}), "amplitude_mm", 0.001, 0.2); });
  EXPECT_NE(std::string(e.what()).find("by name"), std::string::npos) << e.what();
}

TEST(JsonRpcParams, OptionalNumberFallsBackOnlyWhenAbsent) {
  EXPECT_DOUBLE_EQ(optional_number(json::object(), "dwell_s", 2.5, 0.1, 60), 2.5);
  EXPECT_DOUBLE_EQ(optional_number(json{{"dwell_s", nullptr}}, "dwell_s", 2.5, 0.1, 60), 2.5);
  EXPECT_DOUBLE_EQ(optional_number(json{{"dwell_s", 10}}, "dwell_s", 2.5, 0.1, 60), 10.0);
  const auto e = thrown_by([] { optional_number(json{{"dwell_s", 100}}, "dwell_s", 2.5, 0.1, 60); });
  EXPECT_STREQ(e.what(), "invalid parameter 'dwell_s': 100 is outside the allowed range [0.1, 60] s");
}

TEST(JsonRpcParams, Strings) {
  EXPECT_EQ(require_string(json{{"material", "steel"}}, "material"), "steel");
  EXPECT_STREQ(thrown_by([] { require_string(json::object(), "material"); }).what(),
               "missing required parameter 'material' (a non-empty string)");
  EXPECT_STREQ(thrown_by([] { require_string(json{{"material", 3}}, "material"); }).what(),
               "invalid parameter 'material': expected a string, got a number (3)");
  EXPECT_STREQ(thrown_by([] { require_string(json{{"material", ""}}, "material"); }).what(),
               "invalid parameter 'material': must not be empty");
  EXPECT_EQ(optional_string(json::object(), "note", "none"), "none");
  EXPECT_EQ(optional_string(json{{"note", ""}}, "note", "none"), "");
  EXPECT_THROW(optional_string(json{{"note", 1}}, "note", "none"), RpcError);
}

TEST(JsonRpcParams, Integers) {
  EXPECT_EQ(require_integer(json{{"repeats", 3}}, "repeats", 1, 10), 3);
  EXPECT_EQ(require_integer(json{{"repeats", 3.0}}, "repeats", 1, 10), 3);
  EXPECT_STREQ(thrown_by([] { require_integer(json{{"repeats", 2.5}}, "repeats", 1, 10); }).what(),
               "invalid parameter 'repeats': expected a whole number in [1, 10], got a number (2.5)");
  EXPECT_STREQ(thrown_by([] { require_integer(json{{"repeats", 11}}, "repeats", 1, 10); }).what(),
               "invalid parameter 'repeats': 11 is outside the allowed range [1, 10]");
  EXPECT_THROW(require_integer(json{{"repeats", 1e300}}, "repeats", 1, 10), RpcError);
  EXPECT_THROW(require_integer(json{{"repeats", 18446744073709551615ULL}}, "repeats", 1, 10), RpcError);
  EXPECT_STREQ(thrown_by([] { require_integer(json::object(), "repeats", 1, 10); }).what(),
               "missing required parameter 'repeats' (a whole number in [1, 10])");
  EXPECT_EQ(optional_integer(json::object(), "repeats", 2, 1, 10), 2);
}

TEST(JsonRpcParams, Booleans) {
  EXPECT_TRUE(optional_bool(json::object(), "dry_run", true));
  EXPECT_FALSE(optional_bool(json{{"dry_run", false}}, "dry_run", true));
  EXPECT_STREQ(thrown_by([] { optional_bool(json{{"dry_run", "yes"}}, "dry_run", false); }).what(),
               "invalid parameter 'dry_run': expected true or false, got a string (\"yes\")");
}

}  // namespace
}  // namespace rheovane::jsonrpc::testing
