#include "python/arrays.h"

#include <cstring>
#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

namespace wallflow::python {
namespace {

template <typename T>
py::array Copy(const cv::Mat& m, int channels) {
  std::vector<py::ssize_t> shape{m.rows, m.cols};
  if (channels > 1) shape.push_back(channels);
  py::array_t<T> out(shape);
  const std::size_t row_bytes = static_cast<std::size_t>(m.cols) * channels * sizeof(T);
  auto* dst = reinterpret_cast<unsigned char*>(out.mutable_data());
  for (int r = 0; r < m.rows; ++r) std::memcpy(dst + r * row_bytes, m.ptr(r), row_bytes);
  return out;
}

}  // namespace

py::array ImageToNumpy(const cv::Mat& image) {
  if (image.type() == CV_8UC1) return Copy<std::uint8_t>(image, 1);
  if (image.type() != CV_8UC3) throw std::logic_error("ImageToNumpy: not an 8-bit image");
  cv::Mat rgb;
  cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
  return Copy<std::uint8_t>(rgb, 3);
}

py::array FloatToNumpy(const cv::Mat& m) {
  if (m.type() != CV_32FC1 && m.type() != CV_32FC2) throw std::logic_error("FloatToNumpy: not float");
  return Copy<float>(m, m.channels());
}

py::array MaskToNumpy(const cv::Mat& mask) {
  py::array_t<bool> out({mask.rows, mask.cols});
  auto v = out.mutable_unchecked<2>();
  for (int r = 0; r < mask.rows; ++r) {
    const auto* p = mask.ptr<std::uint8_t>(r);
    for (int c = 0; c < mask.cols; ++c) v(r, c) = p[c] != 0;
  }
  return out;
}

cv::Mat GreyFromNumpy(const py::array& frame, const std::string& what) {
  if (!py::isinstance<py::array_t<std::uint8_t>>(frame) ||
      (frame.ndim() != 2 && !(frame.ndim() == 3 && frame.shape(2) == 3))) {
    throw std::invalid_argument(fmt::format(
        "{}: expected an 8-bit image, uint8 of shape (H, W) or (H, W, 3), got {} of {} dimensions",
        what, py::str(frame.dtype()).cast<std::string>(), frame.ndim()));
  }
  const auto c = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(frame);
  const int rows = static_cast<int>(c.shape(0)), cols = static_cast<int>(c.shape(1));
  const cv::Mat view(rows, cols, frame.ndim() == 2 ? CV_8UC1 : CV_8UC3,
                     const_cast<std::uint8_t*>(c.data()));
  cv::Mat grey;
  if (frame.ndim() == 2) {
    grey = view.clone();
  } else {
    cv::cvtColor(view, grey, cv::COLOR_RGB2GRAY);
  }
  return grey;
}

}  // namespace wallflow::python
