#pragma once
/// \file
/// A recorded gyro log: timed three-axis rates read from a CSV file, the
/// mapping of its stored axes into the camera frame C (FLU, vision/camera_model.h),
/// linear interpolation, and the rotation integrated over a frame interval,
/// which is what derotation of one video frame pair needs. Also a timed
/// orientation track (OrientationLog), e.g. a stabilised camera's per-frame
/// image orientation, and the rotation it shows over a frame interval.
///
/// Time: the log's own clock, seconds. A video at video time t_video was
/// recorded at log time t_log = t_video + offset_s (apps/run/video_run.h
/// estimates offset_s).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace wallflow::vision {

/// How the three stored columns of a gyro log map into the camera frame C
/// (x_C optical axis forward, y_C to the image's left, z_C up).
/// rate_C = M_C_raw * (c0, c1, c2).
struct GyroAxisMap {
  /// Parses "A,B,C": one entry per stored column c0, c1, c2, each the camera
  /// axis that column measures, with an optional sign: x, -x, y, -y, z, -z
  /// ("+x" also accepted). E.g. "-y,z,-x" reads c0 as -rate about y_C.
  /// Each axis must appear exactly once, and the map must be a rotation
  /// (determinant +1; a reflection such as "-x,y,z" is refused). Throws std::invalid_argument naming
  /// the option text and the bad entry.
  static GyroAxisMap Parse(const std::string& spec);

 private:
  /// Parse without the check that the map is proper (det = +1), for AllProper.
  static GyroAxisMap ParseSigned(const std::string& spec, bool check_proper);

 public:

  /// The 24 proper (det = +1) signed permutations, in a fixed order; their
  /// specs in the Parse format.
  static std::vector<GyroAxisMap> AllProper();

  Eigen::Matrix3d M_C_raw = Eigen::Matrix3d::Identity();
  std::string spec = "x,y,z";
};

/// Gyro samples: times strictly increasing (s, log clock), rates (rad/s) in
/// whatever frame the columns are (raw stored axes, or C after Mapped()).
/// Between samples the rate is linear in time. Value type.
class GyroLog {
 public:
  /// Reads a CSV: an optional header line (first line not starting with a
  /// number), then rows "t_s,c0,c1,c2" (seconds, rad/s); blank lines and lines
  /// starting with '#' are skipped. Throws std::runtime_error naming the file
  /// if it cannot be opened, and "FILE:LINE: ..." for a row that does not have
  /// four finite numbers, a time not after the previous row's, or fewer than
  /// two rows.
  static GyroLog ReadCsv(const std::string& path);

  /// From samples; `source` names them in errors. Throws std::invalid_argument
  /// on mismatched sizes, fewer than two samples, non-finite values or times
  /// not strictly increasing.
  GyroLog(std::vector<double> t_s, std::vector<Eigen::Vector3d> rate_rad_per_s,
          std::string source);

  /// The same log with every rate multiplied by map.M_C_raw (rates in C).
  GyroLog Mapped(const GyroAxisMap& map) const;

  std::size_t size() const { return t_s_.size(); }
  double t_begin_s() const { return t_s_.front(); }
  double t_end_s() const { return t_s_.back(); }
  const std::vector<double>& t_s() const { return t_s_; }
  const std::vector<Eigen::Vector3d>& rates() const { return rate_; }
  const std::string& source() const { return source_; }
  /// Median time between samples (s).
  double median_interval_s() const;

  /// True if [t0_s, t1_s] lies inside [t_begin_s, t_end_s].
  bool Covers(double t0_s, double t1_s) const;

  /// The rate at t_s, linear between the two neighbouring samples. Throws
  /// std::out_of_range naming the source, t_s and the log's span if t_s is
  /// outside it.
  Eigen::Vector3d RateAt(double t_s) const;

  /// Rotation vector of R_B0B1, the rotation of the body (frame of the rates)
  /// from t0_s to t1_s (t0_s <= t1_s, both covered): the product over the
  /// pieces between samples of exp([w_mid] h), w_mid the interpolated rate at
  /// the piece's midpoint (= its mean: the rate is linear there) and h its
  /// length. Exact for a rate of fixed direction (the angle is then the
  /// integral of the rate); for a turning axis the error per piece is
  /// O(|w|^2 h^3 |dw/dt|). Throws std::out_of_range like RateAt.
  Eigen::Vector3d IntegratedRotation(double t0_s, double t1_s) const;

  /// IntegratedRotation(t0_s, t1_s) / (t1_s - t0_s): the constant rate that
  /// turns the body exactly as the log says over the interval, what
  /// CircleResampler::Resample takes as w_WB_B with dt = t1 - t0 (> 0).
  Eigen::Vector3d MeanRate(double t0_s, double t1_s) const;

 private:
  std::size_t Segment(double t_s) const;  ///< i with t_s in [t_i, t_{i+1}].
  std::vector<double> t_s_;
  std::vector<Eigen::Vector3d> rate_;
  std::string source_;
};

/// Timed orientations R_WV(t_j) of a frame V (rotations from V to a fixed
/// frame W; unit quaternions), strictly increasing times. Between two samples
/// V turns at the constant body rate that takes one to the next (spherical
/// linear interpolation): R_WV(t) = R_WV(t_j) exp(s log(R_WV(t_j)^T R_WV(t_j+1))),
/// s = (t - t_j) / (t_j+1 - t_j), the shorter way round. Value type.
class OrientationLog {
 public:
  /// Throws std::invalid_argument naming source on mismatched sizes, fewer
  /// than two samples, a non-finite or zero quaternion, or times not strictly
  /// increasing. The quaternions are normalised.
  OrientationLog(std::vector<double> t_s, std::vector<Eigen::Quaterniond> q_WV, std::string source);

  std::size_t size() const { return t_s_.size(); }
  double t_begin_s() const { return t_s_.front(); }
  double t_end_s() const { return t_s_.back(); }
  const std::vector<double>& t_s() const { return t_s_; }
  const std::vector<Eigen::Quaterniond>& q_WV() const { return q_; }
  const std::string& source() const { return source_; }
  bool Covers(double t0_s, double t1_s) const { return t0_s >= t_s_.front() && t1_s <= t_s_.back(); }

  /// R_WV at t_s (interpolated as above). Throws std::out_of_range naming the
  /// source, t_s and the span if t_s is outside it.
  Eigen::Quaterniond At(double t_s) const;

  /// Rotation vector of R_V0V1 = R_WV(t0)^T R_WV(t1): the rotation of V from t0
  /// to t1, in V. Throws like At, std::invalid_argument if t1 < t0.
  Eigen::Vector3d RelativeRotation(double t0_s, double t1_s) const;

  /// RelativeRotation(t0_s, t1_s) / (t1_s - t0_s) (t1 > t0): the constant body
  /// rate of V that turns it exactly as the track says over the interval (what
  /// CircleResampler::Resample takes with dt = t1 - t0), as GyroLog::MeanRate.
  Eigen::Vector3d MeanRate(double t0_s, double t1_s) const;

 private:
  std::vector<double> t_s_;
  std::vector<Eigen::Quaterniond> q_;
  std::string source_;
};

}  // namespace wallflow::vision
