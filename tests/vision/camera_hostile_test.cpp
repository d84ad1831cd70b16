// Kannala-Brandt calibration files that declare matrices larger than a camera
// needs: OpenCV would allocate the declared size before reading the data (a
// 48 GB allocation from a 1 KB file, found by tests/fuzz/fuzz_camera.cpp).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "vision/camera_model.h"

namespace wallflow::vision {
namespace {

TEST(CameraHostile, CalibrationDeclaringAHugeMatrixIsRefusedBeforeAllocating) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("wallflow_kb_huge_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(path) << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
                         "camera_matrix: !!opencv-matrix\n   rows: 1000000000\n   cols: 12\n"
                         "   dt: d\n   data: [ 300., 0., 320., 0., 300., 240., 0., 0., 1. ]\n"
                         "distortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n"
                         "   dt: d\n   data: [ 0., 0., 0., 0. ]\n";
  EXPECT_THAT([&] { CameraModel::Parse("kb:" + path.string()); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::HasSubstr("camera_matrix declares more than 16 values")));
  std::filesystem::remove(path);
}

TEST(CameraHostile, CalibrationThatBreaksOpenCvsParserIsAnInvalidArgument) {
  // A fuzzer finding: OpenCV's FileStorage threw std::length_error on it. The
  // corpus file's first byte is fuzz_camera's selector, the rest the YAML.
  std::ifstream in(std::string(WALLFLOW_SOURCE_DIR) + "/tests/fuzz/corpus/camera/kb_length_error",
                   std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1u);
  const auto path = std::filesystem::temp_directory_path() /
                    ("wallflow_kb_len_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(path, std::ios::binary) << bytes.substr(1);
  EXPECT_THAT([&] { CameraModel::Parse("kb:" + path.string()); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::HasSubstr("cannot parse calibration file")));
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace wallflow::vision
