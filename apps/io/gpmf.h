#pragma once
/// \file
/// GPMF, GoPro's metadata format (github.com/gopro/gpmf-parser, README
/// "GPMF Deeper Dive"): a sequence of KLV entries, each a 4-byte key, a type
/// character, a 1-byte structure size, a 16-bit big-endian repeat count, then
/// structure size x repeat bytes of big-endian data padded to a multiple of 4.
/// Type 0 means the data is itself KLV entries (DEVC, STRM nests).
///
/// Errors: GpmfError, one line "NAME: byte OFFSET: key 'KEY': what is wrong",
/// OFFSET the file offset of the entry.

#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace wallflow::io {

class GpmfError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One KLV entry; data views the buffer given to ParseGpmf.
struct GpmfEntry {
  std::string key;               ///< Four characters (non-printable bytes as '?').
  char type = 0;                 ///< Type character; 0 for a nest.
  std::uint8_t struct_size = 0;  ///< Bytes per sample.
  std::uint16_t repeat = 0;      ///< Samples.
  std::span<const std::uint8_t> data;  ///< struct_size * repeat bytes, without the padding.
  std::uint64_t offset = 0;      ///< File offset of the key.
  std::vector<GpmfEntry> children;  ///< The entries inside a nest (type 0).
};

/// The deepest nesting accepted (GoPro files use 2: DEVC > STRM).
inline constexpr int kMaxGpmfDepth = 8;

/// Parses one payload. base_offset is the file offset of bytes[0]; file
/// names the source in errors. Throws GpmfError on an entry that runs past its
/// container, a nest whose contents do not parse, or nesting deeper than
/// kMaxGpmfDepth. Trailing zero bytes (fewer than an entry header) are allowed.
std::vector<GpmfEntry> ParseGpmf(std::span<const std::uint8_t> bytes, std::uint64_t base_offset,
                                 const std::string& file);

/// Bytes of one value of a basic type (b B c s S l L f q F d j J Q U G), 0
/// for any other type character (complex '?', nest, unknown).
std::size_t GpmfTypeSize(char type);

/// The numbers of an entry, repeat x (values per sample), sample-major:
/// integer types as their value, f/d as stored, q as a signed Q15.16 number
/// (value / 65536), Q as signed Q31.32 (value / 2^32), c/B as byte values, F
/// as the 32-bit code. For a complex entry ('?') complex_type is the stream's
/// TYPE string (e.g. "lLlsSSSSSSSBBBb", "f[8]L"); each field gives one value
/// per element. values_per_sample receives the count per sample. Throws
/// GpmfError naming the entry if the structure size is not a whole number of
/// values, or '?' has no TYPE or one that does not add up to the size.
std::vector<double> GpmfNumbers(const GpmfEntry& e, const std::string& file, std::size_t* values_per_sample,
                                std::string_view complex_type = {});

/// The text of a 'c' entry: all its bytes with trailing NULs and spaces
/// dropped (a repeat > 1 of struct_size > 1 concatenates the strings).
std::string GpmfString(const GpmfEntry& e);

}  // namespace wallflow::io
