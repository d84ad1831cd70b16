#include "apps/io/telemetry.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/io/gpmf.h"

namespace wallflow::io {
namespace {

constexpr std::array<const char*, 5> kStreamKeys = {"GYRO", "ACCL", "CORI", "IORI", "GRAV"};

bool IsStreamKey(const std::string& k) {
  return std::find_if(kStreamKeys.begin(), kStreamKeys.end(), [&](const char* s) { return k == s; }) !=
         kStreamKeys.end();
}

/// One stream's samples in one payload, before they are timed.
struct Chunk {
  std::size_t payload = 0;
  std::size_t samples = 0;
};

struct Gathering {
  TelemetryStream stream;
  std::vector<Chunk> chunks;
};

/// The sticky properties seen so far in one STRM (they precede the data they describe).
struct StreamProps {
  std::string name, siun, unit, orin, type;
  std::vector<double> scale;
  std::optional<double> tsmp;
  std::optional<double> stmp_s;
};

/// GPMF text is single-byte (README: 0xB0 degree, 0xB2 squared, 0xB3 cubed,
/// 0xB5 micro, i.e. Latin-1); as UTF-8.
std::string Text(const GpmfEntry& e) {
  std::string out;
  for (char ch : GpmfString(e)) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x80) {
      out += ch;
    } else {
      out += static_cast<char>(0xC0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3F));
    }
  }
  return out;
}

std::vector<double> Numbers(const GpmfEntry& e, const std::string& file) {
  std::size_t per = 0;
  return GpmfNumbers(e, file, &per);
}

/// The first number of an entry (0 if it holds none).
double FirstNumber(const GpmfEntry& e, const std::string& file) {
  const std::vector<double> v = Numbers(e, file);
  return v.empty() ? 0.0 : v[0];
}

void AddSamples(const GpmfEntry& e, const StreamProps& p, const std::string& device, std::size_t payload,
                const std::string& file, Gathering* g) {
  std::size_t per = 0;
  std::vector<double> v = GpmfNumbers(e, file, &per, p.type);
  if (per == 0) return;
  TelemetryStream& s = g->stream;
  if (s.elements != 0 && s.elements != per) {
    throw GpmfError(fmt::format("{}: byte {}: key '{}': {} values per sample, earlier payloads had {}", file,
                                e.offset, e.key, per, s.elements));
  }
  if (!p.scale.empty() && p.scale.size() != 1 && p.scale.size() != per) {
    throw GpmfError(fmt::format("{}: byte {}: key '{}': SCAL has {} values for {} per sample", file, e.offset,
                                e.key, p.scale.size(), per));
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (p.scale.empty()) continue;
    const double d = p.scale.size() == 1 ? p.scale[0] : p.scale[i % per];
    if (d == 0 || !std::isfinite(d)) {
      throw GpmfError(fmt::format("{}: byte {}: key '{}': SCAL {} is not a usable divisor", file, e.offset,
                                  e.key, d));
    }
    v[i] /= d;
  }
  if (s.elements == 0) {
    s.key = e.key;
    s.device = device;
    s.stmp_first_s = p.stmp_s;
  }
  s.elements = per;
  s.name = p.name;
  s.units = p.siun.empty() ? p.unit : p.siun;
  s.orin = p.orin;
  s.scale = p.scale;
  if (p.tsmp && *p.tsmp >= 0 && *p.tsmp < 1.8e19) s.tsmp_last = static_cast<std::uint64_t>(*p.tsmp);
  if (g->chunks.empty() || g->chunks.back().payload != payload) {
    g->chunks.push_back({payload, 0});
    ++s.payloads;
  }
  g->chunks.back().samples += e.repeat;
  s.values.insert(s.values.end(), v.begin(), v.end());
}

void ReadStrm(const GpmfEntry& strm, const std::string& device, std::size_t payload, const std::string& file,
              std::vector<Gathering>* out) {
  StreamProps p;
  for (const GpmfEntry& e : strm.children) {
    if (e.key == "STNM" && e.type == 'c') p.name = Text(e);
    else if (e.key == "SIUN" && e.type == 'c') p.siun = Text(e);
    else if (e.key == "UNIT" && e.type == 'c') p.unit = Text(e);
    else if (e.key == "ORIN" && e.type == 'c') p.orin = Text(e);
    else if (e.key == "TYPE" && e.type == 'c') p.type = Text(e);
    else if (e.key == "SCAL") p.scale = Numbers(e, file);
    else if (e.key == "TSMP") p.tsmp = FirstNumber(e, file);
    else if (e.key == "STMP") p.stmp_s = FirstNumber(e, file) * 1e-6;
    else if (IsStreamKey(e.key) && e.type != 0) {
      auto it = std::find_if(out->begin(), out->end(), [&](const Gathering& g) { return g.stream.key == e.key; });
      if (it == out->end()) {
        out->emplace_back();
        it = out->end() - 1;
        it->stream.key = e.key;
      } else if (it->stream.device != device && !it->stream.device.empty()) {
        continue;  // The same key from a second device: the first device's stream is kept.
      }
      AddSamples(e, p, device, payload, file, &*it);
    }
  }
}

void ReadPayload(const GpmfEntry& devc, std::size_t payload, const std::string& file, std::string* first_device,
                 std::vector<Gathering>* out) {
  std::string device;
  for (const GpmfEntry& e : devc.children) {
    if (e.key == "DVNM" && e.type == 'c') {
      device = Text(e);
      if (first_device->empty()) *first_device = device;
    } else if (e.key == "STRM" && e.type == 0) {
      ReadStrm(e, device, payload, file, out);
    }
  }
}

/// Spreads each payload's samples evenly over its duration (the file comment).
void TimeSamples(const std::vector<Mp4Sample>& payloads, std::uint32_t timescale, Gathering* g) {
  TelemetryStream& s = g->stream;
  const double t0 = static_cast<double>(payloads.front().decode_time);
  std::size_t before_last = 0;
  for (const Chunk& c : g->chunks) {
    const Mp4Sample& p = payloads[c.payload];
    for (std::size_t i = 0; i < c.samples; ++i) {
      const double t = static_cast<double>(p.decode_time) - t0 +
                       static_cast<double>(i) * p.duration / static_cast<double>(c.samples);
      s.t_s.push_back(t / timescale);
    }
  }
  const Chunk& last = g->chunks.back();
  before_last = s.t_s.size() - last.samples;
  const Mp4Sample& lp = payloads[last.payload];
  if (before_last > 0) {
    s.rate_hz = static_cast<double>(before_last) /
                ((static_cast<double>(lp.decode_time) - t0) / timescale -
                 (static_cast<double>(payloads[g->chunks.front().payload].decode_time) - t0) / timescale);
  } else if (lp.duration > 0) {
    s.rate_hz = static_cast<double>(last.samples) * timescale / lp.duration;
  }
}

const Mp4Track* FindGpmfTrack(const Mp4File& mp4) {
  for (const Mp4Track& t : mp4.tracks) {
    if (t.format == "gpmd" && !t.samples.empty()) return &t;
  }
  return nullptr;
}

char Lower(char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); }

/// The C axis ("y", "-x", "z") of a signed G axis letter (ORIN: upper case +).
std::optional<std::string> CameraAxisOfG(char g, bool negative) {
  std::string axis;
  switch (Lower(g)) {
    case 'x': axis = "y"; break;
    case 'y': axis = "-x"; break;
    case 'z': axis = "z"; break;
    default: return std::nullopt;
  }
  if (negative) axis = axis[0] == '-' ? axis.substr(1) : "-" + axis;
  return axis;
}

/// The global settings of moov/udta/GPMF (a DEVC of c and f entries).
void ReadSettings(const Mp4File& mp4, const std::string& file, Telemetry* t) {
  t->firmware = mp4.udta_firmware;
  if (mp4.udta_gpmf.empty()) return;
  std::vector<const GpmfEntry*> todo;
  const std::vector<GpmfEntry> top = ParseGpmf(mp4.udta_gpmf, mp4.udta_gpmf_offset, file);
  for (const GpmfEntry& e : top) todo.push_back(&e);
  while (!todo.empty()) {
    const GpmfEntry& e = *todo.back();
    todo.pop_back();
    for (const GpmfEntry& c : e.children) todo.push_back(&c);
    if (e.type == 'c' && e.key == "MINF") t->camera_model = Text(e);
    if (e.type == 'c' && e.key == "FMWR") t->firmware = Text(e);
    if (e.type == 'c' && e.key == "EISA") t->stabiliser = Text(e);
    if (e.type == 'c' && e.key == "EISE") t->stabilised = Text(e) == "Y";
    if (e.key == "SROT" && e.type != 'c' && e.type != 0) {
      const double ms = FirstNumber(e, file);
      if (ms > 0 && ms < 1000) t->readout_s = ms * 1e-3;
    }
  }
}

}  // namespace

const TelemetryStream* Telemetry::Find(const std::string& key) const {
  for (const TelemetryStream& s : streams) {
    if (s.key == key) return &s;
  }
  return nullptr;
}

Telemetry ReadTelemetry(const ByteSource& source) {
  const std::string& file = source.name();
  const Mp4File mp4 = ReadMp4(source);
  const Mp4Track* track = FindGpmfTrack(mp4);
  if (!track) {
    throw NoTelemetryError(file + ": no GoPro telemetry (no GPMF 'gpmd' track); pass --gyro FILE (a CSV "
                                  "t_s,c0,c1,c2 in rad/s)");
  }
  Telemetry t;
  t.source = file;
  t.payloads = track->samples.size();
  t.timescale = track->timescale;
  t.presentation_start_s = track->PresentationStart_s(mp4.movie_timescale);
  ReadSettings(mp4, file, &t);
  std::vector<Gathering> streams;
  std::vector<std::uint8_t> buf;
  for (std::size_t j = 0; j < track->samples.size(); ++j) {
    const Mp4Sample& p = track->samples[j];
    t.duration_s += static_cast<double>(p.duration) / track->timescale;
    buf.resize(p.size);
    if (!source.Read(p.offset, buf.data(), buf.size())) {
      throw Mp4Error(fmt::format("{}: byte {}: box 'stbl': payload {} ({} bytes) cannot be read", file, p.offset,
                                 j + 1, p.size));
    }
    for (const GpmfEntry& e : ParseGpmf(buf, p.offset, file)) {
      if (e.key == "DEVC" && e.type == 0) ReadPayload(e, j, file, &t.device, &streams);
    }
  }
  for (Gathering& g : streams) {
    if (g.chunks.empty()) continue;
    TimeSamples(track->samples, track->timescale, &g);
    t.streams.push_back(std::move(g.stream));
  }
  return t;
}

Telemetry ReadTelemetry(const std::string& path) { return ReadTelemetry(FileSource(path)); }

std::optional<std::string> CameraAxesOf(const TelemetryStream& s) {
  std::string letters;
  std::vector<bool> negative;
  if (s.orin.size() == 3) {
    for (char c : s.orin) {
      letters += c;
      negative.push_back(std::islower(static_cast<unsigned char>(c)) != 0);
    }
  } else {
    // "Gyroscope (z,x,y)": the axis letters in parentheses, signs optional.
    const auto open = s.name.rfind('('), close = s.name.rfind(')');
    if (open == std::string::npos || close == std::string::npos || close < open) return std::nullopt;
    bool neg = false;
    for (std::size_t i = open + 1; i < close; ++i) {
      const char c = s.name[i];
      if (c == '-') neg = true;
      else if (c == '+' || c == ' ' || c == ',') continue;
      else {
        letters += c;
        negative.push_back(neg);
        neg = false;
      }
    }
  }
  if (letters.size() != 3) return std::nullopt;
  std::string spec;
  for (std::size_t i = 0; i < 3; ++i) {
    const auto a = CameraAxisOfG(letters[i], negative[i]);
    if (!a) return std::nullopt;
    spec += (i ? "," : "") + *a;
  }
  try {
    vision::GyroAxisMap::Parse(spec);  // Each axis once.
  } catch (const std::invalid_argument&) {
    return std::nullopt;
  }
  return spec;
}

vision::GyroLog GyroLogOf(const Telemetry& t) {
  const TelemetryStream* g = t.Find("GYRO");
  if (!g) throw std::runtime_error(t.source + ": the telemetry has no GYRO stream; pass --gyro FILE");
  if (g->elements != 3) {
    throw std::runtime_error(fmt::format("{}: GYRO has {} values per sample, expected 3", t.source, g->elements));
  }
  if (!g->units.empty() && g->units != "rad/s") {
    throw std::runtime_error(fmt::format("{}: GYRO units '{}', expected rad/s", t.source, g->units));
  }
  std::vector<double> time;
  std::vector<Eigen::Vector3d> rate;
  for (std::size_t i = 0; i < g->size(); ++i) {
    time.push_back(g->t_s[i]);
    rate.emplace_back(g->value(i, 0), g->value(i, 1), g->value(i, 2));
  }
  return vision::GyroLog(std::move(time), std::move(rate), t.source + " (GYRO)");
}

namespace {

/// A CORI/IORI sample as a quaternion with its vector part in F's components.
Eigen::Quaterniond QuaternionAt(const TelemetryStream& s, std::size_t i) {
  return Eigen::Quaterniond(s.value(i, 0), s.value(i, 1), s.value(i, 2), s.value(i, 3));
}

/// The same rotation with its axis relabelled from F (x right, y down, z forward) into C (FLU).
Eigen::Quaterniond FToC(const Eigen::Quaterniond& q_F) {
  return Eigen::Quaterniond(q_F.w(), q_F.z(), -q_F.x(), -q_F.y());
}

const TelemetryStream* QuaternionStream(const Telemetry& t, const std::string& key) {
  const TelemetryStream* s = t.Find(key);
  if (s && s->elements != 4) {
    throw std::runtime_error(
        fmt::format("{}: {} has {} values per sample, expected a quaternion (4)", t.source, key, s->elements));
  }
  return s && s->size() >= 2 ? s : nullptr;
}

}  // namespace

std::optional<vision::OrientationLog> CameraOrientationOf(const Telemetry& t) {
  const TelemetryStream* c = QuaternionStream(t, "CORI");
  if (!c) return std::nullopt;
  std::vector<Eigen::Quaterniond> q;
  for (std::size_t i = 0; i < c->size(); ++i) q.push_back(FToC(QuaternionAt(*c, i).conjugate()));
  return vision::OrientationLog(c->t_s, std::move(q), t.source + " (CORI)");
}

std::optional<vision::OrientationLog> ImageOrientationOf(const Telemetry& t) {
  const TelemetryStream* c = QuaternionStream(t, "CORI");
  const TelemetryStream* i = QuaternionStream(t, "IORI");
  if (!c || !i) return std::nullopt;
  if (c->t_s != i->t_s) {
    throw std::runtime_error(fmt::format("{}: CORI ({} samples) and IORI ({} samples) are not sampled together",
                                         t.source, c->size(), i->size()));
  }
  std::vector<Eigen::Quaterniond> q;
  for (std::size_t k = 0; k < c->size(); ++k) {
    q.push_back(FToC((QuaternionAt(*i, k) * QuaternionAt(*c, k)).conjugate()));
  }
  return vision::OrientationLog(c->t_s, std::move(q), t.source + " (CORI, IORI)");
}

std::optional<ImageGravity> ImageGravityOf(const Telemetry& t) {
  const TelemetryStream* g = t.Find("GRAV");
  if (!g || g->size() == 0) return std::nullopt;
  if (g->elements != 3) {
    throw std::runtime_error(fmt::format("{}: GRAV has {} values per sample, expected 3", t.source, g->elements));
  }
  const TelemetryStream* i = QuaternionStream(t, "IORI");
  if (i && i->t_s != g->t_s) {
    throw std::runtime_error(fmt::format("{}: GRAV ({} samples) and IORI ({} samples) are not sampled together",
                                         t.source, g->size(), i->size()));
  }
  ImageGravity r;
  std::vector<Eigen::Vector3d>& down = r.frames_down_C;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < g->size(); ++k) {
    Eigen::Vector3d d_F(g->value(k, 0), g->value(k, 1), g->value(k, 2));
    if (!d_F.allFinite() || !(d_F.norm() > 0)) continue;
    d_F.normalize();
    if (i) d_F = QuaternionAt(*i, k).normalized() * d_F;  // R_VF g_F.
    down.emplace_back(d_F.z(), -d_F.x(), -d_F.y());      // F -> C.
    r.t_s.push_back(g->t_s[k]);
    sum += down.back();
  }
  if (down.empty() || !(sum.norm() > 0)) return std::nullopt;
  r.down_C = sum.normalized();
  double sq = 0;
  for (const Eigen::Vector3d& d : down) {
    const double a = std::atan2(d.cross(r.down_C).norm(), d.dot(r.down_C));
    sq += a * a;
  }
  r.spread_rad = std::sqrt(sq / static_cast<double>(down.size()));
  r.samples = down.size();
  r.source = t.source + (i ? " (GRAV, IORI)" : " (GRAV)");
  return r;
}

std::string StreamCsv(const TelemetryStream& s, const std::string& header) {
  std::string out = header + "\n";
  for (std::size_t i = 0; i < s.size(); ++i) {
    out += fmt::format("{:.6f}", s.t_s[i]);
    for (std::size_t k = 0; k < s.elements; ++k) out += fmt::format(",{:.6f}", s.value(i, k));
    out += "\n";
  }
  return out;
}

std::string TelemetryJson(const Telemetry& t) {
  nlohmann::ordered_json j;
  j["source"] = t.source;
  j["device"] = t.device;
  j["payloads"] = t.payloads;
  j["timescale"] = t.timescale;
  j["duration_s"] = t.duration_s;
  j["presentation_start_s"] = t.presentation_start_s;
  j["camera_model"] = t.camera_model;
  j["firmware"] = t.firmware;
  j["stabilised"] = t.stabilised ? nlohmann::ordered_json(*t.stabilised) : nlohmann::ordered_json();
  j["stabiliser"] = t.stabiliser;
  j["readout_s"] = t.readout_s ? nlohmann::ordered_json(*t.readout_s) : nlohmann::ordered_json();
  nlohmann::ordered_json streams = nlohmann::ordered_json::object();
  for (const TelemetryStream& s : t.streams) {
    nlohmann::ordered_json o;
    o["device"] = s.device;
    o["name"] = s.name;
    o["units"] = s.units;
    o["orin"] = s.orin;
    o["scale"] = s.scale;
    const auto axes = CameraAxesOf(s);
    o["camera_axes"] = axes ? nlohmann::ordered_json(*axes) : nlohmann::ordered_json();
    o["elements"] = s.elements;
    o["samples"] = s.size();
    o["payloads"] = s.payloads;
    o["rate_hz"] = s.rate_hz;
    o["tsmp_last"] = s.tsmp_last;
    o["stmp_first_s"] = s.stmp_first_s ? nlohmann::ordered_json(*s.stmp_first_s) : nlohmann::ordered_json();
    streams[s.key] = o;
  }
  j["streams"] = streams;
  return j.dump(2) + "\n";
}

}  // namespace wallflow::io
