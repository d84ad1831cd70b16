#include "vision/time_offset.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

namespace wallflow::vision {
namespace {

constexpr double kCoarseStep_s = 0.005;
constexpr double kFineStep_s = 0.0002;

/// The log covers every pair at offset d.
bool CoversAll(const OffsetProblem& p, const GyroLog& g, double d) {
  return g.Covers(p.t0_s.front() + d, p.t1_s.back() + d);
}

/// sum_k J_k(gyro mean rate at offset d) over pairs with a fit.
double Unexplained(const OffsetProblem& p, const GyroLog& g, double d) {
  double sum = 0.0;
  for (std::size_t k = 0; k < p.fits.size(); ++k) {
    if (!p.fits[k].ok) continue;
    sum += p.fits[k].J(g.MeanRate(p.t0_s[k] + d, p.t1_s[k] + d));
  }
  return sum;
}

double TotalEnergy(const OffsetProblem& p) {
  double sum = 0.0;
  for (const auto& f : p.fits) sum += f.ok ? f.c : 0.0;
  return sum;
}

/// Depth and width of the best offset's minimum on the coarse curve.
SyncConfidence Confidence(const OffsetProblem& p, const OffsetFit& fit) {
  SyncConfidence c;
  double sum = 0.0;
  std::size_t n = 0;
  for (const RotationFit& f : p.fits) {
    if (!f.ok) continue;
    sum += f.w_fit_C.squaredNorm();
    ++n;
  }
  c.rotation_rms_rad_per_s = n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
  if (fit.curve.size() < 3) return c;
  std::vector<double> e;
  for (const auto& [d, x] : fit.curve) e.push_back(x);
  std::vector<double> sorted = e;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  const auto best = static_cast<std::size_t>(std::max_element(e.begin(), e.end()) - e.begin());
  c.depth = e[best] - median;
  const double level = e[best] - 0.5 * c.depth;
  std::size_t lo = best, hi = best;
  while (lo > 0 && e[lo - 1] >= level) --lo;
  while (hi + 1 < e.size() && e[hi + 1] >= level) ++hi;
  c.width_s = fit.curve[hi].first - fit.curve[lo].first + kCoarseStep_s;
  c.synchronisable = c.depth >= kMinSyncDepth && e[best] >= kMinSyncExplained &&
                     c.rotation_rms_rad_per_s >= kMinSyncRotation_rad_per_s;
  return c;
}

}  // namespace

double ExplainedFraction(const OffsetProblem& p, const GyroLog& g, double offset_s) {
  const double total = TotalEnergy(p);
  if (p.fits.empty() || !(total > 0) || !CoversAll(p, g, offset_s)) return std::numeric_limits<double>::quiet_NaN();
  return 1.0 - Unexplained(p, g, offset_s) / total;
}

OffsetFit GivenOffset(const OffsetProblem& p, const GyroLog& g, double offset_s) {
  OffsetFit fit;
  fit.offset_s = offset_s;
  fit.explained_fraction = ExplainedFraction(p, g, offset_s);
  fit.explained_fraction_zero_offset = ExplainedFraction(p, g, 0.0);
  return fit;
}

OffsetFit EstimateTimeOffset(const OffsetProblem& p, const GyroLog& g, double center_s,
                             double half_range_s) {
  if (p.fits.empty() || p.t0_s.size() != p.fits.size() || p.t1_s.size() != p.fits.size()) {
    throw std::invalid_argument("time offset: no frame pairs");
  }
  const double total = TotalEnergy(p);
  if (!(total > 0)) {
    throw std::invalid_argument("time offset: no frame pair has a rotation fit (too little texture?)");
  }
  // Offsets at which the log covers every pair.
  const double lo = std::max(center_s - half_range_s, g.t_begin_s() - p.t0_s.front());
  const double hi = std::min(center_s + half_range_s, g.t_end_s() - p.t1_s.back());
  if (!(lo <= hi)) {
    throw std::runtime_error(fmt::format(
        "{}: the gyro log ({:.6g} .. {:.6g} s) does not cover the video ({:.6g} .. {:.6g} s) at any "
        "time offset in {:.6g} .. {:.6g} s",
        g.source(), g.t_begin_s(), g.t_end_s(), p.t0_s.front(), p.t1_s.back(), center_s - half_range_s,
        center_s + half_range_s));
  }
  OffsetFit fit;
  fit.estimated = true;
  fit.search_lo_s = lo;
  fit.search_hi_s = hi;
  double best = lo, best_cost = std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(std::floor((hi - lo) / kCoarseStep_s)) + 1;
  for (int i = 0; i <= n; ++i) {
    const double d = std::min(hi, lo + i * kCoarseStep_s);
    const double cost = Unexplained(p, g, d);
    fit.curve.emplace_back(d, 1.0 - cost / total);
    if (cost < best_cost) {
      best_cost = cost;
      best = d;
    }
  }
  const double a = std::max(lo, best - kCoarseStep_s), b = std::min(hi, best + kCoarseStep_s);
  for (double d = a; d <= b + 1e-12; d += kFineStep_s) {
    const double dd = std::min(d, hi);
    const double cost = Unexplained(p, g, dd);
    if (cost < best_cost) {
      best_cost = cost;
      best = dd;
    }
  }
  fit.offset_s = best;
  fit.explained_fraction = 1.0 - best_cost / total;
  fit.explained_fraction_zero_offset = ExplainedFraction(p, g, 0.0);
  fit.confidence = Confidence(p, fit);
  return fit;
}

}  // namespace wallflow::vision
