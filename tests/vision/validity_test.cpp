// Validity tests: texture by the structure tensor's smaller eigenvalue, and
// forward-backward consistency.
#include "vision/validity.h"

#include <gtest/gtest.h>

#include <cmath>

namespace wallflow::vision {
namespace {

// A checkerboard of 4 px squares, contrast 100 levels, has a structure tensor
// whose smaller eigenvalue (cornerMinEigenVal's normalisation) is far above
// 1e-4 near its corners; a flat image has eigenvalue 0; a single straight edge
// (the aperture problem) has one zero eigenvalue and is rejected.
TEST(TextureMask, CornersPassFlatAndSingleEdgesFail) {
  cv::Mat checker(64, 64, CV_8UC1);
  for (int r = 0; r < 64; ++r)
    for (int c = 0; c < 64; ++c) checker.at<std::uint8_t>(r, c) = ((r / 4 + c / 4) % 2) ? 178 : 78;
  const ValidityParams p;
  EXPECT_GT(cv::countNonZero(TextureMask(checker, p)), 0.9 * 64 * 64);
  const cv::Mat flat(64, 64, CV_8UC1, cv::Scalar(100));
  EXPECT_EQ(cv::countNonZero(TextureMask(flat, p)), 0);
  cv::Mat edge(64, 64, CV_8UC1, cv::Scalar(50));
  edge.colRange(32, 64).setTo(200);
  EXPECT_EQ(cv::countNonZero(TextureMask(edge, p)), 0);
}

TEST(TextureMask, RejectsBadInput) {
  EXPECT_THROW(TextureMask(cv::Mat(8, 8, CV_8UC3), {}), std::invalid_argument);
  ValidityParams p;
  p.structure_window_px = 4;
  EXPECT_THROW(TextureMask(cv::Mat(8, 8, CV_8UC1), p), std::invalid_argument);
}

// Uniform forward flow (2, 1) with backward (-2, -1) is consistent wherever the
// end point stays inside; a backward flow that does not cancel is not.
TEST(ForwardBackwardMask, ConsistentAndInconsistentFlows) {
  const cv::Mat fwd(32, 32, CV_32FC2, cv::Scalar(2.0f, 1.0f));
  const cv::Mat bwd(32, 32, CV_32FC2, cv::Scalar(-2.0f, -1.0f));
  const cv::Mat ok = ForwardBackwardMask(fwd, bwd, 0.1);
  // End point inside [0, 31]: columns c + 2 <= 31, rows r + 1 <= 31.
  EXPECT_EQ(cv::countNonZero(ok), 30 * 31);
  EXPECT_EQ(ok.at<std::uint8_t>(0, 0), 255);
  EXPECT_EQ(ok.at<std::uint8_t>(0, 31), 0);
  const cv::Mat wrong(32, 32, CV_32FC2, cv::Scalar(-1.0f, -1.0f));
  EXPECT_EQ(cv::countNonZero(ForwardBackwardMask(fwd, wrong, 0.5)), 0);
  EXPECT_EQ(cv::countNonZero(ForwardBackwardMask(fwd, wrong, 1.5)), 30 * 31);
}

}  // namespace
}  // namespace wallflow::vision
