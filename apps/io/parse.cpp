#include "apps/io/parse.h"

#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <numbers>
#include <stdexcept>

namespace wallflow::loop {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

[[noreturn]] void Fail(std::string_view option, std::string_view text, std::string_view why) {
  throw std::invalid_argument(fmt::format("{}: {} (got '{}')", option, why, text));
}

// Parses the whole of s as a double; nullopt-like failure via bool.
bool ParseWhole(std::string_view s, double& value) {
  s = Trim(s);
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, value);
  return ec == std::errc() && ptr == end;
}

// The option's name without a list item suffix: "--pose (item 2)" -> "--pose".
std::string_view BaseOption(std::string_view option) {
  const auto space = option.find(" (item ");
  return space == std::string_view::npos ? option : option.substr(0, space);
}

}  // namespace

const std::vector<OptionLimit>& OptionLimits() {
  // Positions share the worlds' extent (worlds/limits.h kMaxWorldCoordinate_m).
  static const std::vector<OptionLimit> limits = {
      {"--speed", 0.0, 100.0, "m/s", "kMaxSpeed: 100 m/s"},
      {"--velocity", -100.0, 100.0, "m/s", "kMaxSpeed: 100 m/s"},
      {"--rate", 0.0, 1000.0, "Hz", "kMaxRate: 1 kHz"},
      {"--bearings", 0.0, 4096.0, "", "kMaxBearings: 4096"},
      {"--flow-threads", 0.0, 256.0, "", "kMaxThreads: 256"},
      {"--threads", 0.0, 256.0, "", "kMaxThreads: 256"},
      {"--points", 0.0, 1e6, "", "kMaxPoints: 1e6"},
      {"--height", -1e5, 1e5, "m", "kMaxWorldCoordinate_m: 1e5 m"},
      {"--altitude", -1e5, 1e5, "m", "kMaxWorldCoordinate_m: 1e5 m"},
      {"--distance", -1e5, 1e5, "m", "kMaxWorldCoordinate_m: 1e5 m"},
      {"--radius", -1e3, 1e3, "m", "kMaxRadius: 1 km"},
      {"--dt", 0.0, 3600.0, "s", "kMaxFrameInterval: 1 h"},
      {"--image-noise", -255.0, 255.0, "grey levels", "the 8-bit range"},
      {"--gyro-noise", -100.0, 100.0, "rad/s", "kMaxRate_rad_per_s: 100 rad/s"},
      {"--gyro-bias", -100.0, 100.0, "rad/s", "kMaxRate_rad_per_s: 100 rad/s"},
      {"--gyro", -100.0, 100.0, "rad/s", "kMaxRate_rad_per_s: 100 rad/s"},
      {"--angular-velocity", -100.0, 100.0, "rad/s", "kMaxRate_rad_per_s: 100 rad/s"},
      {"--max-yaw-rate", -100.0, 100.0, "rad/s", "kMaxRate_rad_per_s: 100 rad/s"},
      {"--flow-noise", -100.0, 100.0, "rad/s", "kMaxRate_rad_per_s: 100 rad/s"},
      {"--flow-noise-rel", -100.0, 100.0, "", "kMaxRelativeNoise: 100"},
      {"--log-every", 0.0, 1e9, "", "kMaxLogEvery: 1e9"},
      {"--pose", -1e5, 1e5, "m", "kMaxWorldCoordinate_m: 1e5 m"},
      {"--pose2", -1e5, 1e5, "m", "kMaxWorldCoordinate_m: 1e5 m"},
      {"--start", -1e5, 1e5, "m", "kMaxWorldCoordinate_m: 1e5 m"},
      {"--max-triangles", 0.0, 1e9, "", "kMaxTrianglesOverride: 1e9"},
  };
  return limits;
}

void CheckLimit(double value, std::string_view text, std::string_view option) {
  const std::string_view base = BaseOption(option);
  for (const OptionLimit& l : OptionLimits()) {
    if (l.option != base) continue;
    if (!(value >= l.lo && value <= l.hi)) {
      Fail(option, text,
           fmt::format("outside [{:g}, {:g}]{}{} (the limit {})", l.lo, l.hi,
                       l.unit.empty() ? "" : " ", l.unit, l.name));
    }
  }
}

double ParseFinite(std::string_view text, std::string_view option) {
  double v = 0.0;
  if (!ParseWhole(text, v)) Fail(option, text, "expected a number");
  if (!std::isfinite(v)) Fail(option, text, "must be finite");
  CheckLimit(v, text, option);
  return v;
}

std::uint64_t ParseCount(std::string_view text, std::string_view option, bool allow_zero) {
  const double v = ParseFinite(text, option);
  if (v < 0 || v != std::floor(v) || (!allow_zero && v == 0) || v > 1e15) {
    Fail(option, text, allow_zero ? "expected a non-negative integer" : "expected a positive integer");
  }
  return static_cast<std::uint64_t>(v);
}

double ParseDurationS(std::string_view text, std::string_view option) {
  std::string_view s = Trim(text);
  double scale = 1.0;
  // Longest suffix first: "min" before "s"-free forms, "ms" is not offered.
  if (EndsWith(s, "min")) {
    scale = 60.0;
    s.remove_suffix(3);
  } else if (EndsWith(s, "h")) {
    scale = 3600.0;
    s.remove_suffix(1);
  } else if (EndsWith(s, "s")) {
    s.remove_suffix(1);
  }
  double v = 0.0;
  if (!ParseWhole(s, v)) {
    Fail(option, text, "expected a duration such as 90s, 20min, 1.5h or plain seconds");
  }
  if (!std::isfinite(v)) Fail(option, text, "duration must be finite");
  if (!(v > 0.0)) Fail(option, text, "duration must be > 0");
  const double seconds = v * scale;
  if (!(seconds >= kMinDuration_s && seconds <= kMaxDuration_s)) {
    Fail(option, text,
         fmt::format("duration outside [{:g} s, {:g} h] (the limits kMinDuration_s, kMaxDuration_s)",
                     kMinDuration_s, kMaxDuration_s / 3600.0));
  }
  return seconds;
}

double ParseAngleRad(std::string_view text, std::string_view option) {
  std::string_view s = Trim(text);
  double v = 0.0;
  if (EndsWith(s, "deg")) {
    s.remove_suffix(3);
    if (!ParseWhole(s, v)) Fail(option, text, "expected an angle such as 90deg, 1.57, 3pi/2");
    v *= std::numbers::pi / 180.0;
  } else if (const auto p = s.find("pi"); p != std::string_view::npos) {
    const std::string_view before = Trim(s.substr(0, p));
    std::string_view after = Trim(s.substr(p + 2));
    double factor = 1.0;
    if (!before.empty()) {
      if (before == "-") {
        factor = -1.0;
      } else if (!ParseWhole(before, factor)) {
        Fail(option, text, "expected an angle such as 90deg, 1.57, 3pi/2");
      }
    }
    double divisor = 1.0;
    if (!after.empty()) {
      if (after.front() != '/') Fail(option, text, "expected an angle such as 90deg, 1.57, 3pi/2");
      after.remove_prefix(1);
      if (!ParseWhole(after, divisor) || divisor == 0.0) {
        Fail(option, text, "expected an angle such as 90deg, 1.57, 3pi/2");
      }
    }
    v = factor * std::numbers::pi / divisor;
  } else if (!ParseWhole(s, v)) {
    Fail(option, text, "expected an angle such as 90deg, 1.57, 3pi/2");
  }
  if (!std::isfinite(v)) Fail(option, text, "angle must be finite");
  if (!(std::abs(v) <= kMaxAngle_rad)) {
    Fail(option, text, fmt::format("angle beyond +-{:g} rad (the limit kMaxAngle_rad)", kMaxAngle_rad));
  }
  return v;
}

std::vector<double> ParseList(std::string_view text, std::string_view option,
                              std::size_t min_count, std::size_t max_count,
                              std::size_t angle_from) {
  std::vector<double> out;
  std::string_view rest = text;
  while (true) {
    const auto comma = rest.find(',');
    const std::string_view item = rest.substr(0, comma);
    const std::string item_option = fmt::format("{} (item {})", option, out.size() + 1);
    if (Trim(item).empty()) Fail(option, text, "empty list item");
    out.push_back(out.size() >= angle_from ? ParseAngleRad(item, item_option)
                                           : ParseFinite(item, item_option));
    if (comma == std::string_view::npos) break;
    rest = rest.substr(comma + 1);
  }
  if (out.size() < min_count || out.size() > max_count) {
    Fail(option, text,
         min_count == max_count
             ? fmt::format("expected {} comma-separated values, got {}", min_count, out.size())
             : fmt::format("expected {} to {} comma-separated values, got {}", min_count,
                           max_count, out.size()));
  }
  return out;
}

std::vector<std::pair<double, double>> ParseRanges(std::string_view text,
                                                   std::string_view option) {
  std::vector<std::pair<double, double>> out;
  std::string_view rest = Trim(text);
  if (rest.empty()) Fail(option, text, "expected ranges such as 0:40deg,100:130deg");
  while (true) {
    const auto comma = rest.find(',');
    const std::string_view item = Trim(rest.substr(0, comma));
    const auto colon = item.find(':');
    if (colon == std::string_view::npos) {
      Fail(option, text, fmt::format("range '{}' has no ':' (expected A:B)", item));
    }
    std::string a(Trim(item.substr(0, colon)));
    std::string b(Trim(item.substr(colon + 1)));
    const bool deg = EndsWith(a, "deg") || EndsWith(b, "deg");
    if (deg) {
      if (!EndsWith(a, "deg")) a += "deg";
      if (!EndsWith(b, "deg")) b += "deg";
    }
    const double lo = ParseAngleRad(a, option);
    const double hi = ParseAngleRad(b, option);
    if (!(hi > lo)) Fail(option, text, fmt::format("range '{}' must have end > start", item));
    out.emplace_back(lo, hi);
    if (comma == std::string_view::npos) break;
    rest = rest.substr(comma + 1);
  }
  return out;
}

void CheckAtLeastOneStep(double duration_s, double rate_hz) {
  if (!(std::llround(duration_s * rate_hz) >= 1)) {
    throw std::invalid_argument(fmt::format(
        "--duration: {:g} s at --rate {:g} Hz is no control step (at least {:g} s)", duration_s,
        rate_hz, 0.5 / rate_hz));
  }
}

void CheckSphereGrid(std::size_t n_azimuth, std::size_t n_elevation) {
  if (n_azimuth < 4 || n_azimuth % 4 != 0 || n_elevation < 2 || n_azimuth > 4096 ||
      n_elevation > 2048) {
    throw std::invalid_argument(fmt::format(
        "--sphere-grid: azimuths must be a multiple of 4 in [4, 4096] and elevations in "
        "[2, 2048], got {}x{}",
        n_azimuth, n_elevation));
  }
}

}  // namespace wallflow::loop
