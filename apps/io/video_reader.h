#pragma once
/// \file
/// Decoding a recorded video file frame by frame with its timestamps, through
/// FFmpeg's libavformat/libavcodec directly.
///
/// Why not cv::VideoCapture: OpenCV 4.6's FFmpeg backend gives up after 512
/// consecutive packets of other streams, and GoPro MP4s carry data tracks
/// (the 'fdsc' track) that do exactly that: on data/gopro/karma.mp4 it returns
/// 28 of the 362 frames and then reports a clean end of file. This reader
/// tells the demuxer to discard every stream but the video one.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace wallflow::loop {

/// One decoded frame.
struct VideoFrame {
  cv::Mat bgr;            ///< CV_8UC3.
  cv::Mat grey;           ///< CV_8UC1 (the decoder's luma when it has one).
  double t_s = 0;         ///< Presentation time from the stream's start, seconds.
  std::int64_t index = 0; ///< 0, 1, 2, ... in decoding order.
};

/// Reads the best video stream of a file. Move-only.
class VideoReader {
 public:
  /// Throws std::runtime_error naming the file if it is missing, is not a
  /// container FFmpeg reads, has no video stream, or its codec cannot be opened.
  /// with_bgr false: frames carry the grey image only (bgr empty).
  explicit VideoReader(const std::string& path, bool with_bgr = true);
  ~VideoReader();
  VideoReader(VideoReader&&) noexcept;
  VideoReader& operator=(VideoReader&&) = delete;
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  int width() const;
  int height() const;
  /// Average frame rate from the container (frames/s), 0 if unknown.
  double fps() const;
  /// Frame count from the container, 0 if unknown.
  std::int64_t frame_count_hint() const;
  /// Duration from the container (s), 0 if unknown.
  double duration_s() const;
  const std::string& path() const;

  /// The next frame, or nullopt at the end of the stream. Throws
  /// std::runtime_error naming the file and the frame on a decoding error.
  std::optional<VideoFrame> Next();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A VideoReader decoding ahead on its own thread, at most `capacity` frames
/// ahead of the caller: the same frames in the same order, while the caller
/// works on the previous ones. A decoding error is thrown by the Next that
/// would have returned the frame. Not copyable or movable.
class PrefetchedVideoReader {
 public:
  /// Opens the file here (its errors are thrown here), then starts decoding.
  PrefetchedVideoReader(const std::string& path, bool with_bgr, std::size_t capacity);
  ~PrefetchedVideoReader();
  PrefetchedVideoReader(const PrefetchedVideoReader&) = delete;
  PrefetchedVideoReader& operator=(const PrefetchedVideoReader&) = delete;

  std::optional<VideoFrame> Next();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes 8-bit frames to a video file with OpenCV's FFmpeg writer. fourcc
/// "FFV1" (lossless, .mkv/.avi) or "mp4v" (.mp4). Grey frames when !colour.
/// Throws std::runtime_error naming the file when it cannot be opened.
class VideoWriterFile {
 public:
  VideoWriterFile(const std::string& path, const std::string& fourcc, double fps, cv::Size size,
                  bool colour);
  ~VideoWriterFile();
  VideoWriterFile(const VideoWriterFile&) = delete;
  VideoWriterFile& operator=(const VideoWriterFile&) = delete;
  /// Throws std::invalid_argument on a frame of the wrong size or type.
  void Write(const cv::Mat& frame);
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wallflow::loop
