#pragma once
/// \file
/// The median of a sample, shared by the controller and the benchmark reports.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace wallflow::control {

/// The median of `v` (the mean of the two middle values for an even count); NaN for
/// an empty sample.
inline double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2 == 1) return *mid;
  return 0.5 * (*std::max_element(v.begin(), mid) + *mid);
}

}  // namespace wallflow::control
