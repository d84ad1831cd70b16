// The kb:FILE reader against files written by OpenCV's own cv::FileStorage (the
// independent writer), and its errors: each names the file and the line.
#include "vision/calibration_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <string>

#include "tests/worlds/scene_files.h"

namespace wallflow::vision {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

class CalibrationFile : public worlds::testing::SceneFiles {
 protected:
  CalibrationFile() : SceneFiles("wallflow_calib_") {}
  /// A file with `matrix` in place of camera_matrix's lines 5-9.
  std::string WithCameraMatrix(const std::string& matrix) {
    return Write("c.yaml", "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n" + matrix +
                               "distortion_coefficients: [ 0.1, 0.2, 0.3, 0.4 ]\n");
  }
};

TEST_F(CalibrationFile, ReadsWhatOpenCvWritesInDoubleAndFloat) {
  for (const int depth : {CV_64F, CV_32F}) {
    const std::string path = (dir_ / "cv.yaml").string();
    const double readout_s = 0.01668333;
    cv::Mat K = (cv::Mat_<double>(3, 3) << 300.5, 0, 320.25, 0, 301.75, 240.125, 0, 0, 1);
    cv::Mat D = (cv::Mat_<double>(4, 1) << 0.0646075465208, 0.0391396475566, -0.0413736718562,
                 0.0148987895171);
    K.convertTo(K, depth);
    D.convertTo(D, depth);
    {
      cv::FileStorage fs(path, cv::FileStorage::WRITE);
      fs << "image_width" << 848 << "image_height" << 480 << "camera_matrix" << K
         << "distortion_coefficients" << D << "frame_readout_s" << readout_s;
    }
    const KbCalibration c = ReadKbCalibration(path);
    EXPECT_EQ(c.readout_s, readout_s);
    EXPECT_EQ(c.width, 848);
    EXPECT_EQ(c.height, 480);
    // OpenCV writes floats with 9 significant digits, doubles with 17: either
    // reads back as the value of its type that was written.
    const auto as_written = [&](double v) {
      return depth == CV_32F ? static_cast<double>(static_cast<float>(v)) : v;
    };
    EXPECT_EQ(c.fx, as_written(300.5));
    EXPECT_EQ(c.fy, as_written(301.75));
    EXPECT_EQ(c.cx, as_written(320.25));
    EXPECT_EQ(c.cy, as_written(240.125));
    for (int i = 0; i < 4; ++i) {
      const double read = c.k[static_cast<std::size_t>(i)];
      if (depth == CV_32F) {
        EXPECT_EQ(static_cast<float>(read), D.at<float>(i)) << i;
      } else {
        EXPECT_EQ(read, D.at<double>(i)) << i;
      }
    }
  }
}

TEST_F(CalibrationFile, AcceptsFlatListsAndTheShortDimensionKeys) {
  const std::string path = Write("flat.yaml",
                                 "width: 64\nheight: 48\ncamera_matrix: [ 30, 0, 32, 0, 31, 24, "
                                 "0, 0, 1 ]\ndistortion_coefficients: !!opencv-matrix\n  rows: 1\n"
                                 "  cols: 4\n  dt: f\n  data: [ 1, 2, 3, 4 ]\n");
  const KbCalibration c = ReadKbCalibration(path);
  EXPECT_EQ(c.width, 64);
  EXPECT_EQ(c.height, 48);
  EXPECT_EQ(c.fx, 30);
  EXPECT_EQ(c.fy, 31);
  EXPECT_EQ(c.cx, 32);
  EXPECT_EQ(c.cy, 24);
  EXPECT_EQ(c.k[3], 4);
  EXPECT_FALSE(c.readout_s.has_value());
}

TEST_F(CalibrationFile, ErrorsNameTheFileAndTheLine) {
  const auto expect = [&](const std::string& path, const std::string& what) {
    EXPECT_THAT([&] { ReadKbCalibration(path); },
                ThrowsMessage<std::invalid_argument>(HasSubstr(path + what)));
  };
  expect(WithCameraMatrix("camera_matrix: !!opencv-matrix\n  rows: 2\n  cols: 3\n  dt: d\n"
                          "  data: [ 1, 0, 2, 0, 1, 3 ]\n"),
         ":5: camera_matrix must be a 3x3 matrix");
  expect(WithCameraMatrix("camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
                          "  data: [ 1, 0, 2, 0, 1, 3, 0, 0 ]\n"),
         ":9: camera_matrix data must be a list of rows x cols = 9 numbers");
  expect(WithCameraMatrix("camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: 3d\n"
                          "  data: [ 1, 0, 2, 0, 1, 3, 0, 0, 1 ]\n"),
         ":8: camera_matrix dt '3d' is not a one-channel element type");
  expect(WithCameraMatrix("camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
                          "  data: [ 1, 0, 2, 0, x1, 3, 0, 0, 1 ]\n"),
         ":9: camera_matrix value must be a number, got 'x1'");
  expect(WithCameraMatrix("camera_matrix: !!opencv-matrix\n  rows: 1000000000\n  cols: 12\n"
                          "  dt: d\n  data: [ 1 ]\n"),
         ":5: camera_matrix declares 1000000000x12 values (at most 16)");
  expect(Write("w.yaml", "image_width: 640.5\n"), ":1: no camera_matrix");
  expect(Write("dims.yaml", "camera_matrix: [ 1, 0, 2, 0, 1, 3, 0, 0, 1 ]\n"
                            "distortion_coefficients: [ 0, 0, 0, 0 ]\nimage_width: 640.5\n"),
         ":3: image_width must be an integer, got '640.5'");
  expect(Write("d.yaml", "camera_matrix: [ 1, 0, 2, 0, 1, 3, 0, 0, 1 ]\n"
                         "distortion_coefficients: [ 0, 0, 0 ]\n"),
         ":2: distortion_coefficients must hold 4 values k1..k4");
  expect(Write("bad.yaml", "camera_matrix: [ 1, 0\n"), ":2: malformed YAML");
  const std::string complete = "camera_matrix: [ 1, 0, 2, 0, 1, 3, 0, 0, 1 ]\n"
                               "distortion_coefficients: [ 0, 0, 0, 0 ]\nimage_width: 4\nimage_height: 4\n";
  expect(Write("r.yaml", complete + "frame_readout_s: -0.01\n"), ":5: frame_readout_s must be in [0, 1) s, got -0.01");
  expect(Write("r.yaml", complete + "frame_readout_s: .nan\n"), ":5: frame_readout_s must be in [0, 1) s");
  expect(Write("r.yaml", complete + "frame_readout_s: fast\n"), ":5: frame_readout_s must be a number, got 'fast'");
  expect(Write("list.yaml", "- 1\n- 2\n"), ":1: a calibration must be a mapping");
  expect(Write("nul.yaml", std::string("image_width: 1\0", 15)), ": a NUL byte");
  expect((dir_ / "absent.yaml").string(), ": no such file");
  expect(Write("big.yaml", std::string((1 << 20) + 1, '#')), ": larger than 1 MiB");
}

}  // namespace
}  // namespace wallflow::vision
