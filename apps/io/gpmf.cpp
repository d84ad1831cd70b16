#include "apps/io/gpmf.h"

#include <bit>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

namespace wallflow::io {
namespace {

std::uint64_t BeUint(const std::uint8_t* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}

std::string Key(const std::uint8_t* p) {
  std::string s(4, '?');
  for (int i = 0; i < 4; ++i) {
    if (p[i] >= 0x20 && p[i] < 0x7f) s[static_cast<std::size_t>(i)] = static_cast<char>(p[i]);
  }
  return s;
}

[[noreturn]] void Fail(const std::string& file, std::uint64_t offset, const std::string& key,
                       const std::string& what) {
  throw GpmfError(fmt::format("{}: byte {}: key '{}': {}", file, offset, key, what));
}

void Parse(std::span<const std::uint8_t> bytes, std::uint64_t base, const std::string& file, int depth,
           std::vector<GpmfEntry>* out) {
  std::size_t pos = 0;
  while (pos < bytes.size()) {
    const std::size_t left = bytes.size() - pos;
    if (left < 8) {
      for (std::size_t i = pos; i < bytes.size(); ++i) {
        if (bytes[i] != 0) {
          Fail(file, base + pos, "(payload)", fmt::format("{} trailing bytes, too few for an entry", left));
        }
      }
      return;
    }
    const std::uint8_t* h = bytes.data() + pos;
    GpmfEntry e;
    e.key = Key(h);
    e.type = static_cast<char>(h[4]);
    e.struct_size = h[5];
    e.repeat = static_cast<std::uint16_t>(BeUint(h + 6, 2));
    e.offset = base + pos;
    const std::size_t len = std::size_t{e.struct_size} * e.repeat;
    const std::size_t padded = (len + 3) / 4 * 4;
    if (padded > left - 8) {
      Fail(file, e.offset, e.key,
           fmt::format("{} x {} bytes run past the end of its container ({} bytes left)", e.struct_size,
                       e.repeat, left - 8));
    }
    e.data = bytes.subspan(pos + 8, len);
    if (e.type == 0) {
      if (depth >= kMaxGpmfDepth) Fail(file, e.offset, e.key, "nested too deeply");
      Parse(e.data, e.offset + 8, file, depth + 1, &e.children);
    }
    out->push_back(std::move(e));
    pos += 8 + padded;
  }
}

/// One field of a sample: its type and how many values it repeats.
struct Field {
  char type;
  std::size_t count;
};

std::vector<Field> ParseTypeString(std::string_view t, const GpmfEntry& e, const std::string& file) {
  std::vector<Field> fields;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] == '\0' || t[i] == ' ') continue;
    if (GpmfTypeSize(t[i]) == 0) Fail(file, e.offset, e.key, fmt::format("TYPE '{}': unknown type '{}'", t, t[i]));
    Field f{t[i], 1};
    if (i + 1 < t.size() && t[i + 1] == '[') {
      const std::size_t close = t.find(']', i + 2);
      if (close == std::string_view::npos || close == i + 2 || close - i > 8) {
        Fail(file, e.offset, e.key, fmt::format("TYPE '{}': bad array count", t));
      }
      f.count = 0;
      for (std::size_t k = i + 2; k < close; ++k) {
        if (t[k] < '0' || t[k] > '9') Fail(file, e.offset, e.key, fmt::format("TYPE '{}': bad array count", t));
        f.count = f.count * 10 + static_cast<std::size_t>(t[k] - '0');
      }
      i = close;
    }
    fields.push_back(f);
  }
  return fields;
}

double Decode(char type, const std::uint8_t* p) {
  switch (type) {
    case 'b': return static_cast<std::int8_t>(p[0]);
    case 'B': case 'c': return p[0];
    case 's': return static_cast<std::int16_t>(BeUint(p, 2));
    case 'S': return static_cast<double>(BeUint(p, 2));
    case 'l': return static_cast<std::int32_t>(BeUint(p, 4));
    case 'L': case 'F': return static_cast<double>(BeUint(p, 4));
    case 'f': return std::bit_cast<float>(static_cast<std::uint32_t>(BeUint(p, 4)));
    case 'q': return static_cast<std::int32_t>(BeUint(p, 4)) / 65536.0;
    case 'd': return std::bit_cast<double>(BeUint(p, 8));
    case 'j': return static_cast<double>(static_cast<std::int64_t>(BeUint(p, 8)));
    case 'J': return static_cast<double>(BeUint(p, 8));
    case 'Q': return static_cast<double>(static_cast<std::int64_t>(BeUint(p, 8))) / 4294967296.0;
    default: return std::nan("");  // U (date text), G (GUID): not numbers.
  }
}

}  // namespace

std::vector<GpmfEntry> ParseGpmf(std::span<const std::uint8_t> bytes, std::uint64_t base_offset,
                                 const std::string& file) {
  std::vector<GpmfEntry> out;
  Parse(bytes, base_offset, file, 0, &out);
  return out;
}

std::size_t GpmfTypeSize(char type) {
  switch (type) {
    case 'b': case 'B': case 'c': return 1;
    case 's': case 'S': return 2;
    case 'l': case 'L': case 'f': case 'q': case 'F': return 4;
    case 'd': case 'j': case 'J': case 'Q': return 8;
    case 'U': case 'G': return 16;
    default: return 0;
  }
}

std::vector<double> GpmfNumbers(const GpmfEntry& e, const std::string& file, std::size_t* values_per_sample,
                                std::string_view complex_type) {
  std::vector<Field> fields;
  if (e.type == '?') {
    if (complex_type.empty()) Fail(file, e.offset, e.key, "complex type '?' without a TYPE entry before it");
    fields = ParseTypeString(complex_type, e, file);
  } else {
    const std::size_t size = GpmfTypeSize(e.type);
    if (size == 0) Fail(file, e.offset, e.key, fmt::format("type '{}' is not a number type", e.type));
    if (e.struct_size % size != 0) {
      Fail(file, e.offset, e.key, fmt::format("structure size {} is not a multiple of type '{}' ({} bytes)",
                                              e.struct_size, e.type, size));
    }
    fields.push_back({e.type, e.struct_size / size});
  }
  std::size_t bytes = 0, per_sample = 0;
  for (const Field& f : fields) {
    bytes += GpmfTypeSize(f.type) * f.count;
    per_sample += f.count;
  }
  if (bytes != e.struct_size) {
    Fail(file, e.offset, e.key,
         fmt::format("TYPE '{}' describes {} bytes, the structure size is {}", complex_type, bytes, e.struct_size));
  }
  std::vector<double> out;
  out.reserve(per_sample * e.repeat);
  const std::uint8_t* p = e.data.data();
  for (std::size_t s = 0; s < e.repeat; ++s) {
    for (const Field& f : fields) {
      const std::size_t size = GpmfTypeSize(f.type);
      for (std::size_t k = 0; k < f.count; ++k, p += size) out.push_back(Decode(f.type, p));
    }
  }
  *values_per_sample = per_sample;
  return out;
}

std::string GpmfString(const GpmfEntry& e) {
  std::string s(e.data.begin(), e.data.end());
  while (!s.empty() && (s.back() == '\0' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace wallflow::io
