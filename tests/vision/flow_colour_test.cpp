// The Middlebury colour wheel: zero flow is white, invalid is black, and the
// four axis directions land on the wheel's published hues (colorcode.cpp:
// +u red, -u cyan-ish blue/green side, +v yellow-green, -v blue-magenta).
#include "vision/flow_colour.h"

#include <gtest/gtest.h>

namespace wallflow::vision {
namespace {

cv::Vec3b ColourOf(float u, float v) {
  cv::Mat f(1, 2, CV_32FC2);
  f.at<cv::Vec2f>(0, 0) = cv::Vec2f(u, v);
  f.at<cv::Vec2f>(0, 1) = cv::Vec2f(1.0f, 0.0f);  // sets the scale: |flow| 1 is full saturation
  return FlowToColour(f).at<cv::Vec3b>(0, 0);
}

TEST(FlowToColour, WheelHues) {
  const cv::Vec3b zero = ColourOf(0, 0);
  EXPECT_EQ(zero, cv::Vec3b(255, 255, 255));
  const cv::Vec3b right = ColourOf(1, 0);  // BGR
  EXPECT_EQ(right[2], 255) << "red";
  EXPECT_LT(right[1], 10) << "no green";
  const cv::Vec3b left = ColourOf(-1, 0);
  EXPECT_LT(left[2], 10) << "no red";
  EXPECT_GT(left[1], 200) << "green-cyan";
  const cv::Vec3b down = ColourOf(0, 1);
  EXPECT_GT(down[2], 100);
  EXPECT_GT(down[1], 200) << "yellow-green";
  EXPECT_LT(down[0], 10);
  const cv::Vec3b up = ColourOf(0, -1);
  EXPECT_GT(up[0], 200) << "blue";
  EXPECT_LT(up[1], 10);
}

TEST(FlowToColour, InvalidIsBlack) {
  cv::Mat f(2, 2, CV_32FC2, cv::Scalar(1.0f, 0.0f));
  cv::Mat valid(2, 2, CV_8UC1, cv::Scalar(255));
  valid.at<std::uint8_t>(1, 1) = 0;
  const cv::Mat c = FlowToColour(f, valid);
  EXPECT_EQ(c.at<cv::Vec3b>(1, 1), cv::Vec3b(0, 0, 0));
  EXPECT_NE(c.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_THROW(FlowToColour(cv::Mat(2, 2, CV_8UC1)), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::vision
