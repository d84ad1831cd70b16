#include "apps/io/video_reader.h"

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>
#include <opencv2/videoio.hpp>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

namespace wallflow::loop {
namespace {

std::string AvError(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buf, sizeof(buf));
  return buf;
}

}  // namespace

struct VideoReader::Impl {
  std::string path;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* frame = nullptr;
  SwsContext* to_bgr = nullptr;
  SwsContext* to_grey = nullptr;
  int stream = -1;
  std::int64_t next_index = 0;
  std::int64_t start_pts = AV_NOPTS_VALUE;
  bool flushing = false;
  bool finished = false;
  bool with_bgr = true;

  ~Impl() {
    sws_freeContext(to_bgr);
    sws_freeContext(to_grey);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
  }

  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error(fmt::format("{}: {}", path, what));
  }

  VideoFrame Convert() {
    const int w = frame->width, h = frame->height;
    const auto fmt_in = static_cast<AVPixelFormat>(frame->format);
    if (with_bgr) {
      to_bgr = sws_getCachedContext(to_bgr, w, h, fmt_in, w, h, AV_PIX_FMT_BGR24, SWS_BILINEAR, nullptr,
                                    nullptr, nullptr);
    }
    to_grey = sws_getCachedContext(to_grey, w, h, fmt_in, w, h, AV_PIX_FMT_GRAY8, SWS_BILINEAR,
                                   nullptr, nullptr, nullptr);
    if ((with_bgr && !to_bgr) || !to_grey) {
      Fail(fmt::format("cannot convert pixel format {} to BGR/grey", frame->format));
    }
    VideoFrame out;
    out.grey.create(h, w, CV_8UC1);
    if (with_bgr) {
      out.bgr.create(h, w, CV_8UC3);
      std::uint8_t* dst_bgr[1] = {out.bgr.data};
      int dst_bgr_stride[1] = {static_cast<int>(out.bgr.step[0])};
      sws_scale(to_bgr, frame->data, frame->linesize, 0, h, dst_bgr, dst_bgr_stride);
    }
    std::uint8_t* dst_grey[1] = {out.grey.data};
    int dst_grey_stride[1] = {static_cast<int>(out.grey.step[0])};
    sws_scale(to_grey, frame->data, frame->linesize, 0, h, dst_grey, dst_grey_stride);
    const AVStream* st = format->streams[stream];
    std::int64_t pts = frame->best_effort_timestamp;
    if (pts == AV_NOPTS_VALUE) {
      const double fps = av_q2d(st->avg_frame_rate);
      out.t_s = fps > 0 ? static_cast<double>(next_index) / fps : 0.0;
    } else {
      if (start_pts == AV_NOPTS_VALUE) {
        start_pts = st->start_time != AV_NOPTS_VALUE ? std::min(st->start_time, pts) : pts;
      }
      out.t_s = static_cast<double>(pts - start_pts) * av_q2d(st->time_base);
    }
    out.index = next_index++;
    return out;
  }
};

VideoReader::VideoReader(const std::string& path, bool with_bgr) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  m.with_bgr = with_bgr;
  if (!std::filesystem::is_regular_file(path)) m.Fail("no such video file");
  av_log_set_level(AV_LOG_QUIET);  // Errors are reported as exceptions, in one line.
  int rc = avformat_open_input(&m.format, path.c_str(), nullptr, nullptr);
  if (rc < 0) m.Fail("not a video FFmpeg can read (" + AvError(rc) + ")");
  rc = avformat_find_stream_info(m.format, nullptr);
  if (rc < 0) m.Fail("cannot read the stream information (" + AvError(rc) + ")");
  const AVCodec* decoder = nullptr;
  m.stream = av_find_best_stream(m.format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
  if (m.stream < 0 || decoder == nullptr) m.Fail("has no decodable video stream");
  for (unsigned i = 0; i < m.format->nb_streams; ++i) {
    if (static_cast<int>(i) != m.stream) m.format->streams[i]->discard = AVDISCARD_ALL;
  }
  m.codec = avcodec_alloc_context3(decoder);
  if (!m.codec) m.Fail("cannot allocate a decoder");
  avcodec_parameters_to_context(m.codec, m.format->streams[m.stream]->codecpar);
  m.codec->thread_count = 1;  // Deterministic and leaves the cores to the flow.
  rc = avcodec_open2(m.codec, decoder, nullptr);
  if (rc < 0) m.Fail(fmt::format("cannot open the {} decoder ({})", decoder->name, AvError(rc)));
  if (m.codec->width <= 0 || m.codec->height <= 0) m.Fail("video stream has no frame size");
  m.packet = av_packet_alloc();
  m.frame = av_frame_alloc();
  if (!m.packet || !m.frame) m.Fail("out of memory");
}

VideoReader::~VideoReader() = default;
VideoReader::VideoReader(VideoReader&&) noexcept = default;

int VideoReader::width() const { return impl_->codec->width; }
int VideoReader::height() const { return impl_->codec->height; }
const std::string& VideoReader::path() const { return impl_->path; }

double VideoReader::fps() const {
  const AVStream* st = impl_->format->streams[impl_->stream];
  return st->avg_frame_rate.den != 0 ? av_q2d(st->avg_frame_rate) : 0.0;
}

std::int64_t VideoReader::frame_count_hint() const {
  return impl_->format->streams[impl_->stream]->nb_frames;
}

double VideoReader::duration_s() const {
  const AVStream* st = impl_->format->streams[impl_->stream];
  if (st->duration != AV_NOPTS_VALUE) return static_cast<double>(st->duration) * av_q2d(st->time_base);
  if (impl_->format->duration != AV_NOPTS_VALUE) {
    return static_cast<double>(impl_->format->duration) / AV_TIME_BASE;
  }
  return 0.0;
}

std::optional<VideoFrame> VideoReader::Next() {
  Impl& m = *impl_;
  if (m.finished) return std::nullopt;
  for (;;) {
    int rc = avcodec_receive_frame(m.codec, m.frame);
    if (rc == 0) {
      VideoFrame f = m.Convert();
      av_frame_unref(m.frame);
      return f;
    }
    if (rc == AVERROR_EOF) {
      m.finished = true;
      return std::nullopt;
    }
    if (rc != AVERROR(EAGAIN)) {
      m.Fail(fmt::format("decoding error after frame {} ({})", m.next_index, AvError(rc)));
    }
    if (m.flushing) {
      m.finished = true;
      return std::nullopt;
    }
    rc = av_read_frame(m.format, m.packet);
    if (rc == AVERROR_EOF) {
      m.flushing = true;
      avcodec_send_packet(m.codec, nullptr);
      continue;
    }
    if (rc < 0) m.Fail(fmt::format("read error after frame {} ({})", m.next_index, AvError(rc)));
    if (m.packet->stream_index == m.stream) {
      rc = avcodec_send_packet(m.codec, m.packet);
      if (rc < 0 && rc != AVERROR(EAGAIN)) {
        av_packet_unref(m.packet);
        m.Fail(fmt::format("corrupt video data after frame {} ({})", m.next_index, AvError(rc)));
      }
    }
    av_packet_unref(m.packet);
  }
}

struct VideoWriterFile::Impl {
  cv::VideoWriter writer;
  std::string path;
  cv::Size size;
  bool colour = true;
};

VideoWriterFile::VideoWriterFile(const std::string& path, const std::string& fourcc, double fps,
                                 cv::Size size, bool colour)
    : impl_(std::make_unique<Impl>()) {
  if (fourcc.size() != 4) throw std::invalid_argument("video writer: fourcc must have 4 characters, got '" + fourcc + "'");
  impl_->path = path;
  impl_->size = size;
  impl_->colour = colour;
  impl_->writer.open(path, cv::CAP_FFMPEG,
                     cv::VideoWriter::fourcc(fourcc[0], fourcc[1], fourcc[2], fourcc[3]), fps, size,
                     colour);
  if (!impl_->writer.isOpened()) {
    throw std::runtime_error(fmt::format("{}: cannot open a {} video writer", path, fourcc));
  }
}

VideoWriterFile::~VideoWriterFile() = default;

void VideoWriterFile::Write(const cv::Mat& frame) {
  if (frame.size() != impl_->size || frame.type() != (impl_->colour ? CV_8UC3 : CV_8UC1)) {
    throw std::invalid_argument(fmt::format("{}: frame {}x{} type {} does not match the writer's {}x{}",
                                            impl_->path, frame.cols, frame.rows, frame.type(),
                                            impl_->size.width, impl_->size.height));
  }
  impl_->writer.write(frame);
}

void VideoWriterFile::Close() { impl_->writer.release(); }

struct PrefetchedVideoReader::Impl {
  explicit Impl(VideoReader r) : reader(std::move(r)) {}
  VideoReader reader;
  std::size_t capacity = 1;
  std::mutex mu;
  std::condition_variable ready, room;
  std::deque<VideoFrame> frames;
  bool ended = false, stop = false;
  std::exception_ptr failure;
  std::thread thread;

  void Run() {
    for (;;) {
      std::optional<VideoFrame> f;
      try {
        f = reader.Next();
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        failure = std::current_exception();
        ended = true;
        ready.notify_all();
        return;
      }
      std::unique_lock<std::mutex> lock(mu);
      if (!f) {
        ended = true;
        ready.notify_all();
        return;
      }
      room.wait(lock, [&] { return frames.size() < capacity || stop; });
      if (stop) return;
      frames.push_back(std::move(*f));
      ready.notify_one();
    }
  }
};

PrefetchedVideoReader::PrefetchedVideoReader(const std::string& path, bool with_bgr, std::size_t capacity)
    : impl_(std::make_unique<Impl>(VideoReader(path, with_bgr))) {
  impl_->capacity = std::max<std::size_t>(1, capacity);
  impl_->thread = std::thread([this] { impl_->Run(); });
}

PrefetchedVideoReader::~PrefetchedVideoReader() {
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->stop = true;
  }
  impl_->room.notify_all();
  impl_->thread.join();
}

std::optional<VideoFrame> PrefetchedVideoReader::Next() {
  Impl& m = *impl_;
  std::unique_lock<std::mutex> lock(m.mu);
  m.ready.wait(lock, [&] { return !m.frames.empty() || m.ended; });
  if (m.frames.empty()) {
    if (m.failure) std::rethrow_exception(m.failure);
    return std::nullopt;
  }
  VideoFrame f = std::move(m.frames.front());
  m.frames.pop_front();
  lock.unlock();
  m.room.notify_one();
  return f;
}

}  // namespace wallflow::loop
