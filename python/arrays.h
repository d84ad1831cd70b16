#pragma once
/// \file
/// numpy <-> OpenCV for the module: images are copied both ways (a returned
/// array owns its memory; an input is copied before the GIL is released).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <opencv2/core.hpp>
#include <string>

namespace wallflow::python {

namespace py = pybind11;

/// (H, W) uint8 from CV_8UC1, (H, W, 3) uint8 RGB from CV_8UC3 BGR.
py::array ImageToNumpy(const cv::Mat& image);
/// (H, W) float32 from CV_32FC1, (H, W, 2) float32 from CV_32FC2.
py::array FloatToNumpy(const cv::Mat& m);
/// (H, W) bool from CV_8UC1 (non-zero: true).
py::array MaskToNumpy(const cv::Mat& mask);

/// An 8-bit frame (H, W) grey or (H, W, 3) RGB as CV_8UC1 grey (cv::COLOR_RGB2GRAY).
/// Throws std::invalid_argument naming `what` for another shape or dtype.
cv::Mat GreyFromNumpy(const py::array& frame, const std::string& what);

}  // namespace wallflow::python
