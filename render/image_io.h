#pragma once
/// \file
/// Files the renderer writes: Middlebury .flo flow, EXR range images, PNG.
/// Every function throws std::runtime_error naming the file on failure.

#include <opencv2/core.hpp>
#include <string>

namespace wallflow::render {

/// Middlebury's tag (the float 202021.25, bytes "PIEH") and its code for
/// unknown flow: components above 1e9 mean "no ground truth here".
inline constexpr float kFloTag = 202021.25f;
inline constexpr float kFloUnknown = 1e10f;

/// Writes CV_32FC2 flow (u, v per pixel, pixels) as Middlebury .flo: the tag,
/// int32 width, int32 height, then u v interleaved row by row, little-endian.
/// Where valid (CV_8UC1, same size, optional) is 0, writes kFloUnknown.
void WriteFlo(const std::string& path, const cv::Mat& flow_px, const cv::Mat& valid = cv::Mat());

/// Reads a Middlebury .flo into CV_32FC2. Throws on a bad tag, absurd size or
/// truncated file.
cv::Mat ReadFlo(const std::string& path);

/// Writes a CV_32FC1 range image (metres, +inf allowed) as a single-channel
/// 32-bit float OpenEXR file (channel "Y", which OpenCV, Blender and OpenEXR's
/// tools read as grey). Goes through OpenCV's EXR codec, which Debian's OpenCV
/// 4.6 builds but keeps off unless OPENCV_IO_ENABLE_OPENEXR is set: this
/// function sets it (setenv, not overwriting a user's value) before OpenCV's
/// first EXR call.
void WriteDepthExr(const std::string& path, const cv::Mat& depth_m);

/// Reads an EXR written by WriteDepthExr (or any 1-channel float EXR) into CV_32FC1.
cv::Mat ReadDepthExr(const std::string& path);

/// cv::imwrite with an error naming the file (PNG by extension).
void WritePng(const std::string& path, const cv::Mat& image);

/// cv::imread(path, flags) with the decoders' own messages suppressed (libpng
/// prints "libpng error: ..." on stderr for a truncated PNG before OpenCV
/// returns an empty image): the caller's one-line error is the only output.
/// Returns an empty Mat where cv::imread would; never throws cv::Exception.
cv::Mat ReadImageQuiet(const std::string& path, int flags);

/// cv::imdecode(bytes, flags) the same way (embedded textures of mesh files).
cv::Mat DecodeImageQuiet(const cv::Mat& bytes, int flags);

/// An image file as 8-bit grey for the flow: throws std::runtime_error
/// "OPTION: no such image file 'PATH'" or "OPTION: cannot decode image 'PATH'".
cv::Mat ReadGreyImage(const std::string& path, const std::string& option);

}  // namespace wallflow::render
