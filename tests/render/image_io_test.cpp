// Flow and depth files: byte layout of Middlebury .flo, OpenCV's own .flo
// reader as the independent reference, EXR round trips including +inf.
#include "render/image_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/video/tracking.hpp>
#include <string>
#include <vector>

namespace wallflow::render {
namespace {

std::filesystem::path TempDir() {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("wallflow_image_io_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

cv::Mat SampleFlow() {
  cv::Mat flow(5, 7, CV_32FC2);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 7; ++c) flow.at<cv::Vec2f>(r, c) = cv::Vec2f(c - 0.25f * r, 0.5f * r * c - 3.0f);
  return flow;
}

TEST(ImageIo, FloLayoutIsMiddlebury) {
  const std::string path = (TempDir() / "layout.flo").string();
  const cv::Mat flow = SampleFlow();
  WriteFlo(path, flow);
  std::ifstream in(path, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(bytes.size(), 12u + 7 * 5 * 8);
  EXPECT_EQ(std::string(bytes.data(), 4), "PIEH");  // 202021.25f little-endian.
  std::int32_t w, h;
  std::memcpy(&w, bytes.data() + 4, 4);
  std::memcpy(&h, bytes.data() + 8, 4);
  EXPECT_EQ(w, 7);
  EXPECT_EQ(h, 5);
  // Row 1, column 2: u then v.
  float u, v;
  std::memcpy(&u, bytes.data() + 12 + (1 * 7 + 2) * 8, 4);
  std::memcpy(&v, bytes.data() + 12 + (1 * 7 + 2) * 8 + 4, 4);
  EXPECT_EQ(u, 2 - 0.25f);
  EXPECT_EQ(v, 0.5f * 2 - 3.0f);
}

TEST(ImageIo, FloRoundTripAndOpenCvReadsIt) {
  const std::string path = (TempDir() / "round.flo").string();
  const cv::Mat flow = SampleFlow();
  cv::Mat valid(5, 7, CV_8UC1, cv::Scalar(255));
  valid.at<std::uint8_t>(3, 4) = 0;
  WriteFlo(path, flow, valid);
  const cv::Mat back = ReadFlo(path);
  const cv::Mat ocv = cv::readOpticalFlow(path);
  ASSERT_EQ(ocv.type(), CV_32FC2);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 7; ++c) {
      const cv::Vec2f expect = (r == 3 && c == 4) ? cv::Vec2f(kFloUnknown, kFloUnknown) : flow.at<cv::Vec2f>(r, c);
      EXPECT_EQ(back.at<cv::Vec2f>(r, c), expect);
      EXPECT_EQ(ocv.at<cv::Vec2f>(r, c), expect);
    }
  }
}

TEST(ImageIo, FloErrorsNameTheFile) {
  const std::string path = (TempDir() / "bad.flo").string();
  {
    std::ofstream out(path, std::ios::binary);
    out << "not a flow file at all";
  }
  try {
    ReadFlo(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("bad tag"), std::string::npos);
  }
  // Truncated: a valid header for 100x100 and no data.
  {
    std::ofstream out(path, std::ios::binary);
    const std::int32_t s = 100;
    out.write(reinterpret_cast<const char*>(&kFloTag), 4);
    out.write(reinterpret_cast<const char*>(&s), 4);
    out.write(reinterpret_cast<const char*>(&s), 4);
  }
  EXPECT_THROW(ReadFlo(path), std::runtime_error);
  EXPECT_THROW(ReadFlo((TempDir() / "missing.flo").string()), std::runtime_error);
  EXPECT_THROW(WriteFlo("/nonexistent_dir/x.flo", SampleFlow()), std::runtime_error);
}

TEST(ImageIo, DepthExrRoundTripKeepsInfinityAndBits) {
  const std::string path = (TempDir() / "depth.exr").string();
  cv::Mat depth(6, 9, CV_32FC1);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 9; ++c) depth.at<float>(r, c) = 0.1f + 1.37f * r + 0.011f * c;
  depth.at<float>(2, 3) = std::numeric_limits<float>::infinity();
  WriteDepthExr(path, depth);
  const cv::Mat back = ReadDepthExr(path);
  ASSERT_EQ(back.size(), depth.size());
  // 32-bit float EXR is lossless.
  EXPECT_EQ(std::memcmp(back.data, depth.data, depth.total() * 4), 0);
  EXPECT_TRUE(std::isinf(back.at<float>(2, 3)));
  EXPECT_THROW(WriteDepthExr(path, cv::Mat(3, 3, CV_8UC1)), std::runtime_error);
  EXPECT_THROW(ReadDepthExr((TempDir() / "missing.exr").string()), std::runtime_error);
}

TEST(ImageIo, PngWriteFailureNamesTheFile) {
  try {
    WritePng("/nonexistent_dir/x.png", cv::Mat(2, 2, CV_8UC1, cv::Scalar(0)));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_dir/x.png"), std::string::npos);
  }
}

}  // namespace
}  // namespace wallflow::render
