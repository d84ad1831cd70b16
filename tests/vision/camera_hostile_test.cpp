// Kannala-Brandt calibration files found hostile by tests/fuzz/fuzz_camera.cpp.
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
                  ::testing::HasSubstr("camera_matrix declares 1000000000x12 values")));
  std::filesystem::remove(path);
}

// Fuzzer findings against OpenCV's FileStorage, which read these files before
// vision/calibration_file.cpp did: it threw std::length_error on the first and
// never returned on the second. Each corpus file's first byte is fuzz_camera's
// selector, the rest the YAML.
class CameraHostileCorpus : public ::testing::TestWithParam<const char*> {};

TEST_P(CameraHostileCorpus, IsAnInvalidArgumentNamingTheFile) {
  std::ifstream in(std::string(WALLFLOW_SOURCE_DIR) + "/tests/fuzz/corpus/camera/" + GetParam(),
                   std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1u);
  const auto path = std::filesystem::temp_directory_path() /
                    ("wallflow_kb_" + std::string(GetParam()) + std::to_string(::getpid()));
  std::ofstream(path, std::ios::binary) << bytes.substr(1);
  EXPECT_THAT([&] { CameraModel::Parse("kb:" + path.string()); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr(path.string())));
  std::filesystem::remove(path);
}

INSTANTIATE_TEST_SUITE_P(Findings, CameraHostileCorpus,
                         ::testing::Values("kb_length_error", "kb_opencv_hang"));

}  // namespace
}  // namespace wallflow::vision
