// The kb:FILE calibration, read with yaml-cpp from the layout cv::FileStorage
// writes. Every failure names the file and, where the YAML has one, the line.
#include "vision/calibration_file.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <vector>

namespace wallflow::vision {
namespace {

constexpr std::uintmax_t kMaxFileBytes = 1 << 20;
constexpr int kMaxValues = 16;  // More than any matrix read here holds.

class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void Fail(const YAML::Node& at, const std::string& what) const {
    const YAML::Mark mark = at.Mark();
    const std::string line = mark.is_null() ? "" : ":" + std::to_string(mark.line + 1);
    throw std::invalid_argument(path_ + line + ": " + what);
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::invalid_argument(path_ + ": " + what);
  }

  YAML::Node Key(const YAML::Node& map, const char* key) const {
    const YAML::Node node = map[key];
    if (!node.IsDefined() || node.IsNull()) Fail(map, std::string("no ") + key);
    return node;
  }

  /// A scalar of type T; `kind` names it in the error ("an integer").
  template <typename T>
  T Scalar(const YAML::Node& node, const std::string& what, const char* kind) const {
    if (!node.IsScalar()) Fail(node, what + " must be " + kind);
    try {
      return node.as<T>();
    } catch (const YAML::Exception&) {
      Fail(node, what + " must be " + kind + ", got '" + node.Scalar() + "'");
    }
  }
  int Int(const YAML::Node& node, const std::string& what) const {
    return Scalar<int>(node, what, "an integer");
  }
  double Number(const YAML::Node& node, const std::string& what) const {
    return Scalar<double>(node, what, "a number");
  }

  /// The values of an !!opencv-matrix map (rows x cols, row-major) or of a
  /// flat list, with the matrix's rows (1 for a list).
  std::vector<double> Matrix(const YAML::Node& node, const char* name, int* rows) const {
    const YAML::Node data = MatrixData(node, name, rows);
    std::vector<double> values;
    for (const YAML::Node& v : data) values.push_back(Number(v, std::string(name) + " value"));
    return values;
  }

 private:
  // Returns a new handle: assigning one yaml-cpp Node to another would
  // overwrite the first node's content in the document instead.
  YAML::Node MatrixData(const YAML::Node& node, const char* name, int* rows) const {
    *rows = 1;
    if (!node.IsMap()) {
      if (!node.IsSequence() || node.size() > kMaxValues) {
        Fail(node, std::string(name) + " must be an !!opencv-matrix or a list of numbers");
      }
      return node;
    }
    *rows = Int(Key(node, "rows"), std::string(name) + " rows");
    const int cols = Int(Key(node, "cols"), std::string(name) + " cols");
    if (*rows < 1 || cols < 1 || *rows * static_cast<long>(cols) > kMaxValues) {
      Fail(node, std::string(name) + " declares " + std::to_string(*rows) + "x" +
                     std::to_string(cols) + " values (at most 16)");
    }
    if (const YAML::Node dt = node["dt"]; dt.IsDefined()) {
      const std::string type = dt.IsScalar() ? dt.Scalar() : "";
      const bool one_channel = (type.size() == 1 || (type.size() == 2 && type[0] == '1')) &&
                               std::string("ucwsifdh").find(type.back()) != std::string::npos;
      if (!one_channel) {
        Fail(dt, std::string(name) + " dt '" + type + "' is not a one-channel element type");
      }
    }
    const YAML::Node data = Key(node, "data");
    if (!data.IsSequence() || data.size() != static_cast<std::size_t>(*rows * cols)) {
      Fail(data, std::string(name) + " data must be a list of rows x cols = " +
                     std::to_string(*rows * cols) + " numbers");
    }
    return data;
  }

  std::string path_;
};

}  // namespace

KbCalibration ReadKbCalibration(const std::string& path) {
  const Reader reader(path);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) reader.Fail("no such file");
  if (std::filesystem::file_size(path, ec) > kMaxFileBytes || ec) {
    reader.Fail("larger than 1 MiB: not a calibration file");
  }
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) reader.Fail("cannot read");
  if (text.find('\0') != std::string::npos) reader.Fail("a NUL byte: not a YAML text file");

  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    const std::string line = e.mark.is_null() ? "" : ":" + std::to_string(e.mark.line + 1);
    throw std::invalid_argument(path + line + ": malformed YAML: " + e.msg);
  }
  const YAML::Node& map = root;
  if (!map.IsMap()) reader.Fail(map, "a calibration must be a mapping (camera_matrix: ...)");

  KbCalibration out;
  int rows = 0;
  const YAML::Node k_node = reader.Key(map, "camera_matrix");
  const std::vector<double> k = reader.Matrix(k_node, "camera_matrix", &rows);
  if (k.size() != 9 || (k_node.IsMap() && rows != 3)) {
    reader.Fail(k_node, "camera_matrix must be a 3x3 matrix");
  }
  out.fx = k[0];
  out.cx = k[2];
  out.fy = k[4];
  out.cy = k[5];

  const YAML::Node d_node = reader.Key(map, "distortion_coefficients");
  const std::vector<double> d = reader.Matrix(d_node, "distortion_coefficients", &rows);
  if (d.size() != 4) {
    reader.Fail(d_node, "distortion_coefficients must hold 4 values k1..k4 (OpenCV fisheye)");
  }
  std::copy(d.begin(), d.end(), out.k.begin());

  const auto dimension = [&](const char* key, const char* alias) {
    const YAML::Node n = map[key].IsDefined() ? map[key] : map[alias];
    if (!n.IsDefined()) reader.Fail(map, std::string("no ") + key);
    return reader.Int(n, key);
  };
  out.width = dimension("image_width", "width");
  out.height = dimension("image_height", "height");
  if (const YAML::Node r = map["frame_readout_s"]; r.IsDefined() && !r.IsNull()) {
    const double readout = reader.Number(r, "frame_readout_s");
    if (!(readout >= 0.0 && readout < 1.0)) {
      reader.Fail(r, "frame_readout_s must be in [0, 1) s, got " + r.Scalar());
    }
    out.readout_s = readout;
  }
  return out;
}

}  // namespace wallflow::vision
