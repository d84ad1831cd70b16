#include "vision/gyro_log.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>

namespace wallflow::vision {
namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::string item;
  std::stringstream in(s);
  while (std::getline(in, item, ',')) out.push_back(Trim(item));
  if (!s.empty() && s.back() == ',') out.emplace_back();
  return out;
}

bool ParseDouble(const std::string& s, double* v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, *v);
  return r.ec == std::errc() && r.ptr == e;
}

Eigen::Matrix3d Exp(const Eigen::Vector3d& rotvec) {
  const double angle = rotvec.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rotvec / angle).toRotationMatrix();
}

Eigen::Vector3d Log(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

std::string Span(const std::string& source, const std::vector<double>& t) {
  std::ostringstream s;
  s << source << " covers " << t.front() << " .. " << t.back() << " s";
  return s.str();
}

}  // namespace

GyroAxisMap GyroAxisMap::Parse(const std::string& spec) { return ParseSigned(spec, true); }

GyroAxisMap GyroAxisMap::ParseSigned(const std::string& spec, bool check_proper) {
  const auto parts = SplitComma(spec);
  if (parts.size() != 3) {
    throw std::invalid_argument("--gyro-axes: expected three comma-separated camera axes (e.g. -y,z,-x), got '" +
                                spec + "'");
  }
  GyroAxisMap m;
  m.M_C_raw.setZero();
  std::array<bool, 3> used{false, false, false};
  for (int col = 0; col < 3; ++col) {
    std::string p = parts[static_cast<std::size_t>(col)];
    double sign = 1.0;
    if (!p.empty() && (p[0] == '-' || p[0] == '+')) {
      sign = p[0] == '-' ? -1.0 : 1.0;
      p = p.substr(1);
    }
    if (p.size() != 1 || (p[0] != 'x' && p[0] != 'y' && p[0] != 'z' && p[0] != 'X' && p[0] != 'Y' &&
                          p[0] != 'Z')) {
      throw std::invalid_argument("--gyro-axes: entry '" + parts[static_cast<std::size_t>(col)] +
                                  "' of '" + spec + "' is not one of x, -x, y, -y, z, -z");
    }
    const int axis = std::tolower(p[0]) - 'x';
    if (used[static_cast<std::size_t>(axis)]) {
      throw std::invalid_argument("--gyro-axes: axis " + p + " appears twice in '" + spec + "'");
    }
    used[static_cast<std::size_t>(axis)] = true;
    m.M_C_raw(axis, col) = sign;
  }
  m.spec = spec;
  // A signed permutation with determinant -1 is a mirror: no gyro mounted in
  // a body measures that (it would turn left-handed rotations right-handed).
  if (check_proper && m.M_C_raw.determinant() < 0) {
    throw std::invalid_argument("--gyro-axes: '" + spec +
                                "' is a reflection (determinant -1), not a rotation of the axes; "
                                "flip the sign of one entry");
  }
  return m;
}

std::vector<GyroAxisMap> GyroAxisMap::AllProper() {
  std::vector<GyroAxisMap> out;
  std::array<int, 3> perm{0, 1, 2};
  const char* names = "xyz";
  do {
    for (int signs = 0; signs < 8; ++signs) {
      std::string spec;
      for (int col = 0; col < 3; ++col) {
        if (col > 0) spec += ",";
        if (signs & (1 << col)) spec += "-";
        spec += names[perm[static_cast<std::size_t>(col)]];
      }
      GyroAxisMap m = ParseSigned(spec, false);
      if (m.M_C_raw.determinant() > 0) out.push_back(m);
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  return out;
}

GyroLog GyroLog::ReadCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the gyro CSV");
  std::vector<double> t;
  std::vector<Eigen::Vector3d> w;
  std::string line;
  int line_no = 0;
  bool first_content = true;
  int previous_line = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string s = Trim(line);
    if (s.empty() || s[0] == '#') continue;
    const auto cells = SplitComma(s);
    double t0 = 0;
    if (first_content) {
      first_content = false;
      if (!ParseDouble(cells[0], &t0)) continue;  // A header line.
    }
    const std::string where = path + ":" + std::to_string(line_no) + ": ";
    if (cells.size() != 4) {
      throw std::runtime_error(where + "expected 4 columns t_s,c0,c1,c2, got " +
                               std::to_string(cells.size()) + " in '" + s + "'");
    }
    std::array<double, 4> v{};
    for (std::size_t k = 0; k < 4; ++k) {
      if (!ParseDouble(cells[k], &v[k]) || !std::isfinite(v[k])) {
        throw std::runtime_error(where + "column " + std::to_string(k + 1) + " is not a finite number: '" +
                                 cells[k] + "'");
      }
    }
    if (!t.empty() && !(v[0] > t.back())) {
      std::ostringstream m;
      m << where << "time " << v[0] << " s is not after " << t.back() << " s (line " << previous_line
        << "): times must increase strictly";
      throw std::runtime_error(m.str());
    }
    t.push_back(v[0]);
    w.emplace_back(v[1], v[2], v[3]);
    previous_line = line_no;
  }
  if (t.size() < 2) {
    throw std::runtime_error(path + ": needs at least two gyro rows, found " + std::to_string(t.size()));
  }
  return GyroLog(std::move(t), std::move(w), path);
}

GyroLog::GyroLog(std::vector<double> t_s, std::vector<Eigen::Vector3d> rate_rad_per_s,
                 std::string source)
    : t_s_(std::move(t_s)), rate_(std::move(rate_rad_per_s)), source_(std::move(source)) {
  if (t_s_.size() != rate_.size()) {
    throw std::invalid_argument(source_ + ": " + std::to_string(t_s_.size()) + " times but " +
                                std::to_string(rate_.size()) + " rates");
  }
  if (t_s_.size() < 2) throw std::invalid_argument(source_ + ": needs at least two gyro samples");
  for (std::size_t i = 0; i < t_s_.size(); ++i) {
    if (!std::isfinite(t_s_[i]) || !rate_[i].allFinite()) {
      throw std::invalid_argument(source_ + ": sample " + std::to_string(i) + " is not finite");
    }
    if (i > 0 && !(t_s_[i] > t_s_[i - 1])) {
      throw std::invalid_argument(source_ + ": sample " + std::to_string(i) +
                                  " is not after the previous one (times must increase strictly)");
    }
  }
}

GyroLog GyroLog::Mapped(const GyroAxisMap& map) const {
  std::vector<Eigen::Vector3d> w(rate_.size());
  for (std::size_t i = 0; i < rate_.size(); ++i) w[i] = map.M_C_raw * rate_[i];
  return GyroLog(t_s_, std::move(w), source_);
}

double GyroLog::median_interval_s() const {
  std::vector<double> d(t_s_.size() - 1);
  for (std::size_t i = 0; i + 1 < t_s_.size(); ++i) d[i] = t_s_[i + 1] - t_s_[i];
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

bool GyroLog::Covers(double t0_s, double t1_s) const {
  return t0_s >= t_s_.front() && t1_s <= t_s_.back();
}

std::size_t GyroLog::Segment(double t_s) const {
  if (!(t_s >= t_s_.front() && t_s <= t_s_.back())) {
    std::ostringstream m;
    m << "gyro log time " << t_s << " s is outside the log: " << Span(source_, t_s_);
    throw std::out_of_range(m.str());
  }
  const auto it = std::upper_bound(t_s_.begin(), t_s_.end(), t_s);
  const std::size_t i = static_cast<std::size_t>(it - t_s_.begin());
  return std::min(i == 0 ? 0 : i - 1, t_s_.size() - 2);
}

Eigen::Vector3d GyroLog::RateAt(double t_s) const {
  const std::size_t i = Segment(t_s);
  const double a = (t_s - t_s_[i]) / (t_s_[i + 1] - t_s_[i]);
  return (1.0 - a) * rate_[i] + a * rate_[i + 1];
}

Eigen::Vector3d GyroLog::IntegratedRotation(double t0_s, double t1_s) const {
  if (!(t1_s >= t0_s)) {
    std::ostringstream m;
    m << source_ << ": integration interval " << t0_s << " .. " << t1_s << " s is reversed";
    throw std::invalid_argument(m.str());
  }
  std::size_t i = Segment(t0_s);
  Segment(t1_s);  // Throws if t1 is outside.
  Eigen::Matrix3d R_B0B1 = Eigen::Matrix3d::Identity();
  double a = t0_s;
  // The rate is body-fixed: each later piece multiplies on the right.
  while (a < t1_s) {
    const double b = std::min(t1_s, t_s_[i + 1]);
    if (b > a) R_B0B1 = R_B0B1 * Exp(RateAt(0.5 * (a + b)) * (b - a));
    a = b;
    if (i + 2 < t_s_.size()) ++i;
    else break;
  }
  return Log(R_B0B1);
}

Eigen::Vector3d GyroLog::MeanRate(double t0_s, double t1_s) const {
  if (!(t1_s > t0_s)) {
    std::ostringstream m;
    m << source_ << ": mean rate needs t1 > t0, got " << t0_s << " .. " << t1_s << " s";
    throw std::invalid_argument(m.str());
  }
  return IntegratedRotation(t0_s, t1_s) / (t1_s - t0_s);
}

OrientationLog::OrientationLog(std::vector<double> t_s, std::vector<Eigen::Quaterniond> q_WV, std::string source)
    : t_s_(std::move(t_s)), q_(std::move(q_WV)), source_(std::move(source)) {
  if (t_s_.size() != q_.size()) {
    throw std::invalid_argument(source_ + ": " + std::to_string(t_s_.size()) + " times but " +
                                std::to_string(q_.size()) + " orientations");
  }
  if (t_s_.size() < 2) throw std::invalid_argument(source_ + ": needs at least two orientation samples");
  for (std::size_t i = 0; i < t_s_.size(); ++i) {
    if (!std::isfinite(t_s_[i]) || !q_[i].coeffs().allFinite() || !(q_[i].norm() > 0)) {
      throw std::invalid_argument(source_ + ": orientation sample " + std::to_string(i) +
                                  " is not finite (or is a zero quaternion)");
    }
    if (i > 0 && !(t_s_[i] > t_s_[i - 1])) {
      throw std::invalid_argument(source_ + ": orientation sample " + std::to_string(i) +
                                  " is not after the previous one (times must increase strictly)");
    }
    q_[i].normalize();
  }
}

Eigen::Quaterniond OrientationLog::At(double t_s) const {
  if (!(t_s >= t_s_.front() && t_s <= t_s_.back())) {
    std::ostringstream m;
    m << "orientation time " << t_s << " s is outside the track: " << Span(source_, t_s_);
    throw std::out_of_range(m.str());
  }
  const auto it = std::upper_bound(t_s_.begin(), t_s_.end(), t_s);
  const std::size_t i = std::min(static_cast<std::size_t>(it - t_s_.begin()) - 1, t_s_.size() - 2);
  const double s = (t_s - t_s_[i]) / (t_s_[i + 1] - t_s_[i]);
  Eigen::Quaterniond d = q_[i].conjugate() * q_[i + 1];  // R_V(i)V(i+1).
  if (d.w() < 0) d.coeffs() = -d.coeffs();              // The shorter way round.
  const Eigen::AngleAxisd aa(d);
  return q_[i] * Eigen::Quaterniond(Eigen::AngleAxisd(s * aa.angle(), aa.axis()));
}

Eigen::Vector3d OrientationLog::RelativeRotation(double t0_s, double t1_s) const {
  if (!(t1_s >= t0_s)) {
    std::ostringstream m;
    m << source_ << ": orientation interval " << t0_s << " .. " << t1_s << " s is reversed";
    throw std::invalid_argument(m.str());
  }
  Eigen::Quaterniond d = At(t0_s).conjugate() * At(t1_s);
  if (d.w() < 0) d.coeffs() = -d.coeffs();
  const Eigen::AngleAxisd aa(d);
  return aa.angle() * aa.axis();
}

Eigen::Vector3d OrientationLog::MeanRate(double t0_s, double t1_s) const {
  if (!(t1_s > t0_s)) {
    std::ostringstream m;
    m << source_ << ": mean rate needs t1 > t0, got " << t0_s << " .. " << t1_s << " s";
    throw std::invalid_argument(m.str());
  }
  return RelativeRotation(t0_s, t1_s) / (t1_s - t0_s);
}

}  // namespace wallflow::vision
