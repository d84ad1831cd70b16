#include "apps/io/mp4_boxes.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include <fmt/format.h>

namespace wallflow::io {

FileSource::FileSource(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (!file_) throw std::runtime_error(path + ": cannot open for reading");
  if (std::fseek(file_, 0, SEEK_END) != 0) {
    std::fclose(file_);
    throw std::runtime_error(path + ": cannot seek (not a regular file?)");
  }
  const long end = std::ftell(file_);
  if (end < 0) {
    std::fclose(file_);
    throw std::runtime_error(path + ": cannot tell its size (not a regular file?)");
  }
  size_ = static_cast<std::uint64_t>(end);
}

FileSource::~FileSource() {
  if (file_) std::fclose(file_);
}

bool FileSource::Read(std::uint64_t offset, void* dst, std::size_t n) const {
  if (offset > size_ || n > size_ - offset) return false;
  if (n == 0) return true;
  if (offset > static_cast<std::uint64_t>(std::numeric_limits<long>::max())) return false;
  if (std::fseek(file_, static_cast<long>(offset), SEEK_SET) != 0) return false;
  return std::fread(dst, 1, n, file_) == n;
}

bool MemorySource::Read(std::uint64_t offset, void* dst, std::size_t n) const {
  if (offset > bytes_.size() || n > bytes_.size() - offset) return false;
  if (n > 0) std::memcpy(dst, bytes_.data() + offset, n);
  return true;
}

namespace {

std::uint32_t Be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

std::uint64_t Be64(const std::uint8_t* p) { return (std::uint64_t{Be32(p)} << 32) | Be32(p + 4); }

/// A four-character code as text, non-printable bytes as '?'.
std::string FourCC(const std::uint8_t* p) {
  std::string s(4, '?');
  for (int i = 0; i < 4; ++i) {
    if (p[i] >= 0x20 && p[i] < 0x7f) s[static_cast<std::size_t>(i)] = static_cast<char>(p[i]);
  }
  return s;
}

[[noreturn]] void Fail(const std::string& file, std::uint64_t offset, const std::string& box,
                       const std::string& what) {
  throw Mp4Error(fmt::format("{}: byte {}: box '{}': {}", file, offset, box, what));
}

/// A box inside the moov buffer: its type, its file offset and its body.
struct Box {
  std::string type;
  std::uint64_t offset = 0;  ///< File offset of the box header.
  std::span<const std::uint8_t> body;
  std::uint64_t body_offset = 0;  ///< File offset of body[0].
};

/// Big-endian fields of one box's body, read in order; running past the body
/// is an error naming the box and the field's offset.
class Fields {
 public:
  Fields(const Box& box, const std::string& file) : box_(box), file_(file) {}
  std::uint8_t U8() { return *Take(1); }
  std::uint32_t U32() { return Be32(Take(4)); }
  std::uint64_t U64() { return Be64(Take(8)); }
  std::string Code() { return FourCC(Take(4)); }
  void Skip(std::size_t n) { Take(n); }
  std::size_t remaining() const { return box_.body.size() - pos_; }
  /// Version of a full box (the flags are skipped).
  std::uint8_t Version() {
    const std::uint8_t v = U8();
    Skip(3);
    return v;
  }
  /// Checks that count entries of entry_bytes each follow.
  void NeedEntries(std::uint64_t count, std::size_t entry_bytes, const char* what) {
    if (count > remaining() / entry_bytes) {
      Error(fmt::format("{} {} entries ({} bytes each) announced, {} bytes left", count, what, entry_bytes,
                        remaining()));
    }
  }
  [[noreturn]] void Error(const std::string& what) const {
    Fail(file_, box_.body_offset + pos_, box_.type, what);
  }

 private:
  const std::uint8_t* Take(std::size_t n) {
    if (n > remaining()) Error(fmt::format("truncated: needs {} more bytes, has {}", n, remaining()));
    const std::uint8_t* p = box_.body.data() + pos_;
    pos_ += n;
    return p;
  }
  const Box& box_;
  const std::string& file_;
  std::size_t pos_ = 0;
};

/// The boxes inside a container's body. A box overrunning the body is an
/// error; fewer than 8 trailing bytes that are all zero (QuickTime's
/// terminator) are allowed.
std::vector<Box> Children(const Box& parent, const std::string& file) {
  std::vector<Box> out;
  std::size_t pos = 0;
  const auto body = parent.body;
  while (pos < body.size()) {
    const std::uint64_t at = parent.body_offset + pos;
    const std::size_t left = body.size() - pos;
    if (left < 8) {
      if (std::all_of(body.begin() + static_cast<std::ptrdiff_t>(pos), body.end(), [](auto b) { return b == 0; })) {
        break;
      }
      Fail(file, at, parent.type, fmt::format("{} trailing bytes, too few for a box header", left));
    }
    std::uint64_t size = Be32(body.data() + pos);
    const std::string type = FourCC(body.data() + pos + 4);
    std::size_t header = 8;
    if (size == 1) {
      if (left < 16) Fail(file, at, type, "truncated 64-bit box size");
      size = Be64(body.data() + pos + 8);
      header = 16;
    } else if (size == 0) {
      size = left;
    }
    if (size < header || size > left) {
      Fail(file, at, type,
           fmt::format("size {} does not fit its parent '{}' ({} bytes left)", size, parent.type, left));
    }
    out.push_back({type, at, body.subspan(pos + header, static_cast<std::size_t>(size) - header),
                   at + header});
    pos += static_cast<std::size_t>(size);
  }
  return out;
}

const Box* Find(const std::vector<Box>& boxes, const char* type) {
  for (const Box& b : boxes) {
    if (b.type == type) return &b;
  }
  return nullptr;
}

const Box& Need(const std::vector<Box>& boxes, const Box& parent, const char* type, const std::string& file) {
  const Box* b = Find(boxes, type);
  if (!b) Fail(file, parent.offset, parent.type, fmt::format("has no '{}' box", type));
  return *b;
}

/// The raw tables of one stbl, before they are combined into samples.
struct SampleTables {
  std::uint32_t constant_size = 0;
  std::uint64_t count = 0;
  std::vector<std::uint32_t> sizes;                       ///< stsz (empty if constant_size).
  std::vector<std::pair<std::uint32_t, std::uint32_t>> stts;  ///< (count, delta)
  std::vector<std::pair<std::uint32_t, std::uint32_t>> stsc;  ///< (first_chunk, samples_per_chunk)
  std::vector<std::uint64_t> chunks;                      ///< stco or co64
};

void ReadStsz(const Box& b, const std::string& file, std::uint64_t file_size, SampleTables* t) {
  Fields f(b, file);
  f.Version();
  t->constant_size = f.U32();
  t->count = f.U32();
  if (t->constant_size == 0) {
    f.NeedEntries(t->count, 4, "sample size");
    t->sizes.resize(static_cast<std::size_t>(t->count));
    for (auto& s : t->sizes) s = f.U32();
  } else if (t->count > file_size / t->constant_size) {
    f.Error(fmt::format("{} samples of {} bytes do not fit in the file ({} bytes)", t->count, t->constant_size,
                        file_size));
  }
}

void ReadStts(const Box& b, const std::string& file, SampleTables* t) {
  Fields f(b, file);
  f.Version();
  const std::uint32_t n = f.U32();
  f.NeedEntries(n, 8, "time-to-sample");
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t count = f.U32();
    t->stts.emplace_back(count, f.U32());
  }
}

void ReadStsc(const Box& b, const std::string& file, SampleTables* t) {
  Fields f(b, file);
  f.Version();
  const std::uint32_t n = f.U32();
  f.NeedEntries(n, 12, "sample-to-chunk");
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t first = f.U32();
    const std::uint32_t per_chunk = f.U32();
    f.Skip(4);  // sample description index
    if (first == 0 || (!t->stsc.empty() && first <= t->stsc.back().first)) {
      f.Error(fmt::format("entry {}: first chunk {} is not after the previous entry's", i, first));
    }
    t->stsc.emplace_back(first, per_chunk);
  }
}

void ReadChunkOffsets(const Box& b, const std::string& file, bool wide, SampleTables* t) {
  Fields f(b, file);
  f.Version();
  const std::uint32_t n = f.U32();
  f.NeedEntries(n, wide ? 8 : 4, "chunk offset");
  t->chunks.resize(n);
  for (auto& c : t->chunks) c = wide ? f.U64() : f.U32();
}

/// Combines the tables: chunk k holds the samples_per_chunk of the last stsc
/// entry whose first chunk is <= k; within a chunk samples follow each other.
std::vector<Mp4Sample> CombineTables(const SampleTables& t, const Box& stbl, const std::string& file,
                                     std::uint64_t file_size) {
  std::uint64_t stts_total = 0;
  for (const auto& [count, delta] : t.stts) stts_total += count;
  if (stts_total != t.count) {
    Fail(file, stbl.offset, "stbl",
         fmt::format("stts times {} samples but stsz sizes {}", stts_total, t.count));
  }
  std::vector<Mp4Sample> samples(static_cast<std::size_t>(t.count));
  std::size_t s = 0, entry = 0;
  for (std::size_t chunk = 0; chunk < t.chunks.size() && s < samples.size(); ++chunk) {
    while (entry + 1 < t.stsc.size() && t.stsc[entry + 1].first <= chunk + 1) ++entry;
    if (t.stsc.empty() || t.stsc[entry].first > chunk + 1) {
      Fail(file, stbl.offset, "stsc", fmt::format("no entry covers chunk {}", chunk + 1));
    }
    std::uint64_t offset = t.chunks[chunk];
    for (std::uint32_t k = 0; k < t.stsc[entry].second && s < samples.size(); ++k, ++s) {
      const std::uint32_t size = t.constant_size ? t.constant_size : t.sizes[s];
      if (offset > file_size || size > file_size - offset) {
        Fail(file, stbl.offset, "stbl",
             fmt::format("sample {} (byte {}, {} bytes) runs past the end of the file ({} bytes): truncated?",
                         s + 1, offset, size, file_size));
      }
      samples[s].offset = offset;
      samples[s].size = size;
      offset += size;
    }
  }
  if (s < samples.size()) {
    Fail(file, stbl.offset, "stbl",
         fmt::format("the chunks of stco/co64 and stsc hold {} of the {} samples", s, samples.size()));
  }
  std::uint64_t time = 0;
  s = 0;
  for (const auto& [count, delta] : t.stts) {
    for (std::uint32_t k = 0; k < count; ++k, ++s) {
      samples[s].decode_time = time;
      samples[s].duration = delta;
      time += delta;
    }
  }
  return samples;
}

std::vector<Mp4Sample> ReadSampleTable(const Box& stbl, const std::string& file, std::uint64_t file_size) {
  const std::vector<Box> kids = Children(stbl, file);
  SampleTables t;
  ReadStsz(Need(kids, stbl, "stsz", file), file, file_size, &t);
  ReadStts(Need(kids, stbl, "stts", file), file, &t);
  ReadStsc(Need(kids, stbl, "stsc", file), file, &t);
  if (const Box* co64 = Find(kids, "co64")) {
    ReadChunkOffsets(*co64, file, true, &t);
  } else {
    ReadChunkOffsets(Need(kids, stbl, "stco", file), file, false, &t);
  }
  return CombineTables(t, stbl, file, file_size);
}

std::string ReadSampleFormat(const Box& stsd, const std::string& file) {
  Fields f(stsd, file);
  f.Version();
  // ffmpeg writes an stsd announcing one entry but holding none for tracks it
  // cannot describe (GoPro's 'fdsc'): the format is then unknown, not an error.
  if (f.U32() == 0 || f.remaining() < 8) return "";
  f.Skip(4);  // the first entry's size
  return f.Code();
}

std::vector<Mp4Edit> ReadEditList(const Box& elst, const std::string& file) {
  Fields f(elst, file);
  const std::uint8_t version = f.Version();
  const std::uint32_t n = f.U32();
  f.NeedEntries(n, version == 1 ? 20 : 12, "edit");
  std::vector<Mp4Edit> edits(n);
  for (Mp4Edit& e : edits) {
    if (version == 1) {
      e.segment_duration = f.U64();
      e.media_time = static_cast<std::int64_t>(f.U64());
    } else {
      e.segment_duration = f.U32();
      e.media_time = static_cast<std::int32_t>(f.U32());
    }
    f.Skip(4);  // media rate
  }
  return edits;
}

/// mdhd and mvhd share their start: version, two times, then the timescale
/// and a duration (32 or 64 bits by version).
std::pair<std::uint32_t, std::uint64_t> ReadTimescale(const Box& b, const std::string& file) {
  Fields f(b, file);
  const bool v1 = f.Version() == 1;
  f.Skip(v1 ? 16 : 8);
  const std::uint32_t timescale = f.U32();
  const std::uint64_t duration = v1 ? f.U64() : f.U32();
  if (timescale == 0) f.Error("timescale 0");
  return {timescale, duration};
}

Mp4Track ReadTrack(const Box& trak, const std::string& file, std::uint64_t file_size) {
  Mp4Track track;
  const std::vector<Box> kids = Children(trak, file);
  if (const Box* tkhd = Find(kids, "tkhd")) {
    Fields f(*tkhd, file);
    f.Skip(f.Version() == 1 ? 16 : 8);
    track.track_id = f.U32();
  }
  if (const Box* edts = Find(kids, "edts")) {
    const std::vector<Box> edts_kids = Children(*edts, file);
    if (const Box* elst = Find(edts_kids, "elst")) track.edits = ReadEditList(*elst, file);
  }
  const Box& mdia = Need(kids, trak, "mdia", file);
  const std::vector<Box> mdia_kids = Children(mdia, file);
  std::tie(track.timescale, track.media_duration) = ReadTimescale(Need(mdia_kids, mdia, "mdhd", file), file);
  {
    Fields f(Need(mdia_kids, mdia, "hdlr", file), file);
    f.Version();
    f.Skip(4);  // pre_defined (QuickTime: the component type)
    track.handler = f.Code();
  }
  const Box& minf = Need(mdia_kids, mdia, "minf", file);
  const std::vector<Box> minf_kids = Children(minf, file);
  const Box& stbl = Need(minf_kids, minf, "stbl", file);
  track.stbl_offset = stbl.offset;
  const std::vector<Box> stbl_kids = Children(stbl, file);
  track.format = ReadSampleFormat(Need(stbl_kids, stbl, "stsd", file), file);
  track.samples = ReadSampleTable(stbl, file, file_size);
  return track;
}

/// The top-level moov box: found by walking the headers (moov may come before
/// or after mdat), then read whole.
std::vector<std::uint8_t> ReadMoov(const ByteSource& src, std::uint64_t* moov_offset, std::uint64_t* body_offset) {
  const std::string& file = src.name();
  const std::uint64_t end = src.size();
  std::uint64_t pos = 0;
  while (pos < end) {
    std::uint8_t h[16];
    if (end - pos < 8) Fail(file, pos, "(file)", fmt::format("{} trailing bytes, too few for a box header", end - pos));
    src.Read(pos, h, 8);
    std::uint64_t size = Be32(h);
    const std::string type = FourCC(h + 4);
    std::uint64_t header = 8;
    if (size == 1) {
      if (!src.Read(pos + 8, h + 8, 8)) Fail(file, pos, type, "truncated 64-bit box size");
      size = Be64(h + 8);
      header = 16;
    } else if (size == 0) {
      size = end - pos;
    }
    if (size < header || size > end - pos) {
      Fail(file, pos, type,
           fmt::format("size {} runs past the end of the file ({} bytes from here): truncated?", size, end - pos));
    }
    if (type == "moov") {
      if (size - header > kMaxMoovBytes) Fail(file, pos, type, fmt::format("{} bytes is too large", size));
      std::vector<std::uint8_t> body(static_cast<std::size_t>(size - header));
      if (!src.Read(pos + header, body.data(), body.size())) Fail(file, pos, type, "cannot be read");
      *moov_offset = pos;
      *body_offset = pos + header;
      return body;
    }
    pos += size;
  }
  throw Mp4Error(fmt::format("{}: byte {}: no 'moov' box (not an MP4/QuickTime file, or truncated)", file, end));
}

}  // namespace

double Mp4Track::PresentationStart_s(std::uint32_t movie_timescale) const {
  double delay_s = 0.0;
  for (const Mp4Edit& e : edits) {
    if (e.media_time < 0) {
      if (movie_timescale > 0) delay_s += static_cast<double>(e.segment_duration) / movie_timescale;
      continue;
    }
    return delay_s - static_cast<double>(e.media_time) / timescale;
  }
  return delay_s;
}

Mp4File ReadMp4(const ByteSource& source) {
  Mp4File mp4;
  const std::string& file = source.name();
  std::uint64_t body_offset = 0;
  const std::vector<std::uint8_t> moov_bytes = ReadMoov(source, &mp4.moov_offset, &body_offset);
  const Box moov{"moov", mp4.moov_offset, moov_bytes, body_offset};
  const std::vector<Box> kids = Children(moov, file);
  if (const Box* mvhd = Find(kids, "mvhd")) mp4.movie_timescale = ReadTimescale(*mvhd, file).first;
  for (const Box& b : kids) {
    if (b.type == "trak") mp4.tracks.push_back(ReadTrack(b, file, source.size()));
  }
  if (const Box* udta = Find(kids, "udta")) {
    const std::vector<Box> user = Children(*udta, file);
    if (const Box* g = Find(user, "GPMF")) {
      mp4.udta_gpmf.assign(g->body.begin(), g->body.end());
      mp4.udta_gpmf_offset = g->body_offset;
    }
    if (const Box* f = Find(user, "FIRM")) {
      for (std::uint8_t c : f->body) {
        if (c < 0x20 || c >= 0x7f) break;
        mp4.udta_firmware += static_cast<char>(c);
      }
    }
  }
  return mp4;
}

}  // namespace wallflow::io
