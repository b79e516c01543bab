#include <gtest/gtest.h>

#include <sstream>

#include "commands.hpp"
#include "format.hpp"

using namespace rheovane::cli;

TEST(FrequencySpec, RangeAndList) {
  EXPECT_EQ(parse_frequency_spec("30:700:20"), (std::vector<double>{30, 700, 20}));
  EXPECT_EQ(parse_frequency_spec("30,50,70.5"), (std::vector<double>{30, 50, 70.5}));
  EXPECT_EQ(parse_frequency_spec("100"), (std::vector<double>{100}));
}

TEST(FrequencySpec, GarbageSaysWhatIsExpected) {
  for (const char* bad : {"", "30:700", "a:b:c", "30:700:20:5", "30,x"}) {
    try {
      parse_frequency_spec(bad);
      FAIL() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("start:stop:step"), std::string::npos) << e.what();
    }
  }
}

TEST(Format, TransitionsShowTheoryAndNullsAsDashes) {
  std::ostringstream os;
  print_transitions(os, {{"moving", true}, {"f1_hz", 97.1}, {"f1_err_hz", 2.0}, {"f_max_hz", 150.0},
                         {"omega_max_rad_s", 0.12}, {"f2_hz", nullptr}, {"f2_err_hz", nullptr}, {"f1_theory_hz", 97.7},
                         {"note", "no recovery in range"}});
  const std::string s = os.str();
  EXPECT_NE(s.find("97.1"), std::string::npos);
  EXPECT_NE(s.find("97.7"), std::string::npos);
  EXPECT_NE(s.find("f2    = -"), std::string::npos) << s;
}

TEST(Format, ProgressBar) {
  EXPECT_EQ(progress_bar(5, 10, 10), "[#####.....] 5/10");
  EXPECT_EQ(progress_bar(0, 0, 4), "[....] 0/0");
}
