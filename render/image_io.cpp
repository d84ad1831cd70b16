#include "render/image_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <mutex>

#include <bit>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <vector>

namespace wallflow::render {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the .flo writer assumes a little-endian host");

/// OpenCV reads OPENCV_IO_ENABLE_OPENEXR once, at its first EXR call.
void EnableOpenExr() {
  static std::once_flag once;
  std::call_once(once, [] { ::setenv("OPENCV_IO_ENABLE_OPENEXR", "1", /*overwrite=*/0); });
}

constexpr int kMaxFloSide = 1 << 16;

}  // namespace

void WriteFlo(const std::string& path, const cv::Mat& flow_px, const cv::Mat& valid) {
  if (flow_px.type() != CV_32FC2 || flow_px.empty()) {
    throw std::runtime_error(path + ": flow to write must be a non-empty CV_32FC2 image");
  }
  if (!valid.empty() && (valid.type() != CV_8UC1 || valid.size() != flow_px.size())) {
    throw std::runtime_error(path + ": validity mask must be CV_8UC1 of the flow's size");
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  const std::int32_t w = flow_px.cols, h = flow_px.rows;
  out.write(reinterpret_cast<const char*>(&kFloTag), 4);
  out.write(reinterpret_cast<const char*>(&w), 4);
  out.write(reinterpret_cast<const char*>(&h), 4);
  std::vector<float> row(static_cast<std::size_t>(w) * 2);
  for (int r = 0; r < h; ++r) {
    const float* f = flow_px.ptr<float>(r);
    const std::uint8_t* m = valid.empty() ? nullptr : valid.ptr<std::uint8_t>(r);
    for (int c = 0; c < w; ++c) {
      const bool ok = m == nullptr || m[c] != 0;
      row[2 * c] = ok ? f[2 * c] : kFloUnknown;
      row[2 * c + 1] = ok ? f[2 * c + 1] : kFloUnknown;
    }
    out.write(reinterpret_cast<const char*>(row.data()), static_cast<std::streamsize>(row.size() * 4));
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

cv::Mat ReadFlo(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open .flo file");
  float tag = 0.0f;
  std::int32_t w = 0, h = 0;
  in.read(reinterpret_cast<char*>(&tag), 4);
  in.read(reinterpret_cast<char*>(&w), 4);
  in.read(reinterpret_cast<char*>(&h), 4);
  if (!in || tag != kFloTag) throw std::runtime_error(path + ": not a Middlebury .flo file (bad tag)");
  if (w < 1 || h < 1 || w > kMaxFloSide || h > kMaxFloSide) {
    throw std::runtime_error(path + ": .flo size " + std::to_string(w) + "x" + std::to_string(h) +
                             " out of range");
  }
  cv::Mat flow(h, w, CV_32FC2);
  for (int r = 0; r < h; ++r) {
    in.read(reinterpret_cast<char*>(flow.ptr<float>(r)), static_cast<std::streamsize>(w) * 8);
  }
  if (!in) throw std::runtime_error(path + ": .flo file truncated");
  return flow;
}

void WriteDepthExr(const std::string& path, const cv::Mat& depth_m) {
  if (depth_m.type() != CV_32FC1 || depth_m.empty()) {
    throw std::runtime_error(path + ": depth to write must be a non-empty CV_32FC1 image");
  }
  EnableOpenExr();
  bool ok = false;
  try {
    ok = cv::imwrite(path, depth_m, {cv::IMWRITE_EXR_TYPE, cv::IMWRITE_EXR_TYPE_FLOAT});
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot write EXR: " + e.err);
  }
  if (!ok) throw std::runtime_error(path + ": cannot write EXR (OpenCV without OpenEXR?)");
}

cv::Mat ReadDepthExr(const std::string& path) {
  EnableOpenExr();
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot read EXR: " + e.err);
  }
  if (img.empty()) throw std::runtime_error(path + ": cannot read EXR");
  if (img.type() != CV_32FC1) {
    throw std::runtime_error(path + ": expected a 1-channel float EXR, got type " +
                             std::to_string(img.type()));
  }
  return img;
}

void WritePng(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot write image: " + e.err);
  }
  if (!ok) throw std::runtime_error(path + ": cannot write image");
}

namespace {

/// `decode()` with file descriptor 2 pointed at /dev/null: the decoders write
/// there directly (one call at a time: the descriptor is process-wide). A
/// cv::Exception gives an empty image.
template <typename Decode>
cv::Mat Quietly(const Decode& decode) {
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);
  std::fflush(stderr);
  const int saved = ::dup(STDERR_FILENO);
  const int null = ::open("/dev/null", O_WRONLY);
  if (saved >= 0 && null >= 0) ::dup2(null, STDERR_FILENO);
  cv::Mat img;
  try {
    img = decode();
  } catch (const cv::Exception&) {
    img.release();
  }
  std::fflush(stderr);
  if (saved >= 0 && null >= 0) ::dup2(saved, STDERR_FILENO);
  if (saved >= 0) ::close(saved);
  if (null >= 0) ::close(null);
  return img;
}

}  // namespace

cv::Mat ReadImageQuiet(const std::string& path, int flags) {
  return Quietly([&] { return cv::imread(path, flags); });
}

cv::Mat DecodeImageQuiet(const cv::Mat& bytes, int flags) {
  return Quietly([&] { return cv::imdecode(bytes, flags); });
}

cv::Mat ReadGreyImage(const std::string& path, const std::string& option) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw std::runtime_error(option + ": no such image file '" + path + "'");
  }
  cv::Mat grey = ReadImageQuiet(path, cv::IMREAD_GRAYSCALE);
  if (grey.empty()) throw std::runtime_error(option + ": cannot decode image '" + path + "'");
  return grey;
}

}  // namespace wallflow::render
