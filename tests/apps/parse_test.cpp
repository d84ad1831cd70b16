// Durations, angles, lists and bearing ranges: SI values against hand
// conversions, and errors that name the option and the value.
#include "apps/io/parse.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace wallflow::loop {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// Decimal literals and products of two doubles: exact to a few ulps.
constexpr double kTol = 1e-12;

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ParseDuration, UnitsConvertToSeconds) {
  EXPECT_NEAR(ParseDurationS("90s", "--duration"), 90.0, kTol);
  EXPECT_NEAR(ParseDurationS("20min", "--duration"), 1200.0, kTol);
  EXPECT_NEAR(ParseDurationS("12h", "--duration"), 43200.0, kTol);
  EXPECT_NEAR(ParseDurationS("1.5h", "--duration"), 5400.0, kTol);
  EXPECT_NEAR(ParseDurationS("2.5", "--duration"), 2.5, kTol);
  EXPECT_NEAR(ParseDurationS(" 7 ", "--duration"), 7.0, kTol);
}

TEST(ParseDuration, BadValuesNameOptionAndValue) {
  for (const char* bad : {"-5s", "0", "abc", "5 parsecs", "", "nan", "inf", "1e400s", "h"}) {
    const std::string msg = ErrorOf([&] { ParseDurationS(bad, "--duration"); });
    EXPECT_THAT(msg, AllOf(HasSubstr("--duration"), HasSubstr(std::string("'") + bad + "'")))
        << bad;
  }
}

TEST(ParseAngle, DegreesAndMultiplesOfPi) {
  constexpr double pi = std::numbers::pi;
  EXPECT_NEAR(ParseAngleRad("90deg", "--a"), pi / 2, kTol);
  EXPECT_NEAR(ParseAngleRad("-45deg", "--a"), -pi / 4, kTol);
  EXPECT_NEAR(ParseAngleRad("3pi/2", "--a"), 1.5 * pi, kTol);
  EXPECT_NEAR(ParseAngleRad("pi", "--a"), pi, kTol);
  EXPECT_NEAR(ParseAngleRad("-pi/2", "--a"), -pi / 2, kTol);
  EXPECT_NEAR(ParseAngleRad("0.5pi", "--a"), pi / 2, kTol);
  EXPECT_NEAR(ParseAngleRad("1.25", "--a"), 1.25, kTol);
  for (const char* bad : {"", "deg", "pi/0", "3pi*2", "nan", "infdeg", "x"}) {
    EXPECT_THAT(ErrorOf([&] { ParseAngleRad(bad, "--theta-r"); }), HasSubstr("--theta-r")) << bad;
  }
}

TEST(ParseFinite, RejectsNanInfAndJunk) {
  EXPECT_EQ(ParseFinite("-2.5", "--x"), -2.5);
  EXPECT_EQ(ParseFinite("+3", "--x"), 3.0);
  for (const char* bad : {"nan", "NaN", "inf", "-inf", "1,5", "2m", ""}) {
    EXPECT_THAT(ErrorOf([&] { ParseFinite(bad, "--speed"); }), HasSubstr("--speed")) << bad;
  }
}

TEST(ParseList, CountsAndAngleItems) {
  const auto v = ParseList("1,-2.5,90deg", "--start", 3, 3, 2);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0], 1.0);
  EXPECT_EQ(v[1], -2.5);
  EXPECT_NEAR(v[2], std::numbers::pi / 2, kTol);
  EXPECT_THAT(ErrorOf([] { ParseList("1,2", "--start", 3, 3, 2); }),
              AllOf(HasSubstr("--start"), HasSubstr("expected 3")));
  EXPECT_THAT(ErrorOf([] { ParseList("1,,2", "--start", 3, 3, 2); }), HasSubstr("empty"));
  EXPECT_THAT(ErrorOf([] { ParseList("1,nan,2", "--start", 3, 3, 2); }), HasSubstr("item 2"));
  EXPECT_THAT(ErrorOf([] { ParseList("1,2,3,4,5,6,7", "--pose", 4, 6, 3); }),
              HasSubstr("4 to 6"));
}

TEST(ParseRanges, DegreeSuffixAppliesToBothEnds) {
  const auto r = ParseRanges("0:40deg,100deg:130", "--mask");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_NEAR(r[0].first, 0.0, kTol);
  EXPECT_NEAR(r[0].second, 40.0 * std::numbers::pi / 180, kTol);
  EXPECT_NEAR(r[1].first, 100.0 * std::numbers::pi / 180, kTol);
  EXPECT_NEAR(r[1].second, 130.0 * std::numbers::pi / 180, kTol);
  const auto rad = ParseRanges("0:pi/2", "--mask");
  EXPECT_NEAR(rad[0].second, std::numbers::pi / 2, kTol);
  for (const char* bad : {"", "10deg", "40:10deg", "a:b", "0:40deg,"}) {
    EXPECT_THAT(ErrorOf([&] { ParseRanges(bad, "--mask"); }), HasSubstr("--mask")) << bad;
  }
}

}  // namespace
}  // namespace wallflow::loop
