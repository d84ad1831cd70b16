// --gyro-axes must describe a rotation of the axes: a signed permutation with
// determinant -1 mirrors the measured rotations and is refused.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "vision/gyro_log.h"

namespace wallflow::vision {
namespace {

TEST(GyroAxesReflection, ImproperMapsAreRefusedProperOnesAccepted) {
  // Determinant of a signed permutation: the permutation's parity times the
  // product of the signs, computed here independently of the parser.
  int refused = 0, accepted = 0;
  const char* axes[] = {"x", "y", "z"};
  const int perms[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
  for (int p = 0; p < 6; ++p) {
    const int parity = p < 3 ? 1 : -1;
    for (int signs = 0; signs < 8; ++signs) {
      std::string spec;
      int sign_product = 1;
      for (int c = 0; c < 3; ++c) {
        const bool neg = (signs >> c) & 1;
        sign_product *= neg ? -1 : 1;
        spec += std::string(c ? "," : "") + (neg ? "-" : "") + axes[perms[p][c]];
      }
      if (parity * sign_product < 0) {
        EXPECT_THAT([&] { GyroAxisMap::Parse(spec); },
                    ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("reflection")))
            << spec;
        ++refused;
      } else {
        EXPECT_NO_THROW(GyroAxisMap::Parse(spec)) << spec;
        ++accepted;
      }
    }
  }
  EXPECT_EQ(refused, 24);
  EXPECT_EQ(accepted, 24);
  EXPECT_EQ(GyroAxisMap::AllProper().size(), 24u);
}

}  // namespace
}  // namespace wallflow::vision
