#pragma once
/// \file
/// The sample tables of an ISO base media file (MP4, ISO/IEC 14496-12) or a
/// QuickTime movie (.mov, Apple's QTFF, the same box layout): for each track
/// its handler, sample format, timescale, edit list and, per sample, the byte
/// offset, size, decode time and duration, assembled from stsd, stts, stsc,
/// stsz, and stco or co64 (stz2, the compact size table, is not read).
///
/// Read from a ByteSource so that a multi-gigabyte file is never loaded: the
/// top level is walked header by header (moov before or after mdat), and only
/// the moov box is read into memory (at most kMaxMoovBytes).
///
/// Errors: Mp4Error, a std::runtime_error whose message is one line
/// "NAME: byte OFFSET: box 'TYPE': what is wrong", OFFSET the file offset of
/// the box (or field) at fault.

#include <cstdint>
#include <cstdio>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace wallflow::io {

/// Random access to the bytes of a file or a buffer.
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual std::uint64_t size() const = 0;
  /// Copies n bytes from offset into dst; returns false (copying nothing) if
  /// [offset, offset + n) is not inside the source.
  virtual bool Read(std::uint64_t offset, void* dst, std::size_t n) const = 0;
  /// The name used in errors (the path, or "<memory>").
  virtual const std::string& name() const = 0;
};

/// A file opened for reading. Throws std::runtime_error naming the path if it
/// cannot be opened. Move-only (holds the open file).
class FileSource final : public ByteSource {
 public:
  explicit FileSource(const std::string& path);
  ~FileSource() override;
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;
  std::uint64_t size() const override { return size_; }
  bool Read(std::uint64_t offset, void* dst, std::size_t n) const override;
  const std::string& name() const override { return path_; }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  std::uint64_t size_ = 0;
};

/// A view of bytes owned by the caller (which must outlive it).
class MemorySource final : public ByteSource {
 public:
  MemorySource(std::span<const std::uint8_t> bytes, std::string name = "<memory>")
      : bytes_(bytes), name_(std::move(name)) {}
  std::uint64_t size() const override { return bytes_.size(); }
  bool Read(std::uint64_t offset, void* dst, std::size_t n) const override;
  const std::string& name() const override { return name_; }

 private:
  std::span<const std::uint8_t> bytes_;
  std::string name_;
};

/// A malformed or truncated file: the message names the file, byte offset and box.
class Mp4Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The largest moov box read (bytes); a larger one is reported as an error.
inline constexpr std::uint64_t kMaxMoovBytes = 256ull << 20;

/// One sample (a video frame, a telemetry payload) of a track.
struct Mp4Sample {
  std::uint64_t offset = 0;  ///< Byte offset in the file.
  std::uint32_t size = 0;    ///< Bytes.
  std::uint64_t decode_time = 0;  ///< Media timescale units from the track's start (sum of stts deltas before it).
  std::uint32_t duration = 0;     ///< Its stts delta (media timescale units).
};

/// One entry of an edit list (elst): segment_duration in the movie's
/// timescale, media_time in the track's (-1: an empty edit, a delay).
struct Mp4Edit {
  std::uint64_t segment_duration = 0;
  std::int64_t media_time = 0;
};

struct Mp4Track {
  std::uint32_t track_id = 0;
  std::string handler;       ///< hdlr handler type: "vide", "soun", "meta", "tmcd", ...
  std::string format;        ///< First stsd entry's format: "avc1", "gpmd", ...
  std::uint32_t timescale = 0;      ///< mdhd units per second (> 0).
  std::uint64_t media_duration = 0; ///< mdhd duration (timescale units).
  std::vector<Mp4Edit> edits;
  std::vector<Mp4Sample> samples;
  std::uint64_t stbl_offset = 0;  ///< File offset of the stbl box (for errors about the samples).

  /// The movie time (s) at which media time 0 of this track is presented, from
  /// the edit list: the empty edits before the first media edit, minus that
  /// edit's media_time; 0 without an edit list. (Later edits, which cut or
  /// repeat media, are not applied: telemetry is timed continuously.)
  double PresentationStart_s(std::uint32_t movie_timescale) const;
};

struct Mp4File {
  std::uint32_t movie_timescale = 0;  ///< mvhd units per second.
  std::uint64_t moov_offset = 0;      ///< File offset of the moov box.
  std::vector<Mp4Track> tracks;
  /// GoPro's user data: the body of moov/udta/GPMF (global settings as GPMF,
  /// empty if absent) and its file offset, and the text of moov/udta/FIRM
  /// (the HERO5's firmware string, empty if absent).
  std::vector<std::uint8_t> udta_gpmf;
  std::uint64_t udta_gpmf_offset = 0;
  std::string udta_firmware;
};

/// Reads the box tree and every track's sample table. Throws Mp4Error (see
/// the file comment) on a truncated file, a box that overruns its parent, a
/// missing moov, a sample table whose tables disagree (stsz count vs stts
/// total, chunks referenced by stsc but absent from stco) or a sample outside
/// the file.
Mp4File ReadMp4(const ByteSource& source);

}  // namespace wallflow::io
