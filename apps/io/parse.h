#pragma once
/// \file
/// Parsing of command-line and config values into SI quantities: durations,
/// angles, lists, poses and bearing ranges. Every function throws
/// std::invalid_argument with a one-line message naming the option and the value.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace wallflow::loop {

/// The physical range of a numeric option: values outside [lo, hi] are refused
/// with an error naming the limit (ParseFinite, and ParseList's items, check
/// every option listed in OptionLimits()).
struct OptionLimit {
  std::string_view option;  ///< "--speed"; list items ("--pose (item 1)") use the list's.
  double lo, hi;
  std::string_view unit;
  std::string_view name;    ///< The limit as the error names it.
};
const std::vector<OptionLimit>& OptionLimits();

/// Throws std::invalid_argument if `option` has a limit and value is outside it.
void CheckLimit(double value, std::string_view text, std::string_view option);

/// Durations: 1 ms (a control step of the fastest rate) to 1000 h.
inline constexpr double kMinDuration_s = 1e-3;
inline constexpr double kMaxDuration_s = 1000.0 * 3600.0;
/// Angles: beyond a million radians a double's phase keeps only ~1e-10 rad.
inline constexpr double kMaxAngle_rad = 1e6;

/// A finite double (no NaN, no inf) within the option's OptionLimit, if it has
/// one. `option` names the culprit in errors.
double ParseFinite(std::string_view text, std::string_view option);

/// A whole number >= 0 (> 0 unless allow_zero) and at most 1e15, within the
/// option's OptionLimit if it has one.
std::uint64_t ParseCount(std::string_view text, std::string_view option, bool allow_zero);

/// A duration in seconds in [kMinDuration_s, kMaxDuration_s]: plain seconds ("90", "2.5"), or with a unit
/// suffix s, min, h ("90s", "20min", "1.5h", "12h").
double ParseDurationS(std::string_view text, std::string_view option);

/// An angle in radians: plain radians ("1.5708"), "deg" suffix ("90deg"), or
/// multiples of pi ("pi", "1.5pi", "3pi/2", "pi/2").
double ParseAngleRad(std::string_view text, std::string_view option);

/// A comma-separated list of finite doubles with between min_count and
/// max_count entries. Element k is an angle (accepting "deg"/"pi") when
/// angle_from <= k, otherwise a plain number.
std::vector<double> ParseList(std::string_view text, std::string_view option,
                              std::size_t min_count, std::size_t max_count,
                              std::size_t angle_from = static_cast<std::size_t>(-1));

/// Bearing ranges "A:B,C:D" (angles, "deg" suffix allowed on either end; a
/// suffix on one end applies to both), each in radians, e.g. "0:40deg,100:130deg".
std::vector<std::pair<double, double>> ParseRanges(std::string_view text,
                                                   std::string_view option);

/// Throws std::invalid_argument naming --duration if duration_s at rate_hz
/// rounds to no control step (a run must fly at least one).
void CheckAtLeastOneStep(double duration_s, double rate_hz);

/// Checks a sphere grid's size (--sphere-grid): azimuths a multiple of 4 in [4, 4096],
/// elevations in [2, 2048]. Throws std::invalid_argument naming the option.
void CheckSphereGrid(std::size_t n_azimuth, std::size_t n_elevation);

}  // namespace wallflow::loop
