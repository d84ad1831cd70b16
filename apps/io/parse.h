#pragma once
/// \file
/// Parsing of command-line and config values into SI quantities: durations,
/// angles, lists, poses and bearing ranges. Every function throws
/// std::invalid_argument with a one-line message naming the option and the value.

#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace wallflow::loop {

/// A finite double (no NaN, no inf). `option` names the culprit in errors.
double ParseFinite(std::string_view text, std::string_view option);

/// A duration in seconds, > 0: plain seconds ("90", "2.5"), or with a unit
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

/// Checks a sphere grid's size (--sphere-grid): azimuths a multiple of 4 in [4, 4096],
/// elevations in [2, 2048]. Throws std::invalid_argument naming the option.
void CheckSphereGrid(std::size_t n_azimuth, std::size_t n_elevation);

}  // namespace wallflow::loop
