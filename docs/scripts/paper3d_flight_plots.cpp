// Figures of docs/paper-3d.md Section 9b: nearer-wall distance and altitude over time in
// the canyon on the rendered sensor, the paper's full bands against the windowed bands.
// Built as the CMake target paper3d_flight_plots (-DWALLFLOW_DOC_SCRIPTS=ON) and run
// by docs/scripts/paper3d_flights.sh: BUILD/bin/paper3d_flight_plots OUT docs/img.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/io/plots.h"

namespace {

// Columns of trajectory.csv by name.
std::map<std::string, std::vector<double>> ReadCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream h(line);
  for (std::string c; std::getline(h, c, ',');) names.push_back(c);
  std::map<std::string, std::vector<double>> cols;
  while (std::getline(in, line)) {
    std::stringstream r(line);
    std::size_t k = 0;
    for (std::string c; std::getline(r, c, ',') && k < names.size(); ++k) {
      cols[names[k]].push_back(std::strtod(c.c_str(), nullptr));
    }
  }
  return cols;
}

void Write(const cv::Mat& img, const std::string& path) {
  std::ofstream(path, std::ios::binary) << wallflow::loop::EncodePng(img);
  std::printf("wrote %s\n", path.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s FLIGHTS_DIR IMG_DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1], img = argv[2];
  const std::vector<std::pair<std::string, std::string>> runs = {
      {"canyon-rendered-bands-90-90", "full bands (paper)"},
      {"canyon-rendered", "windowed 45/30 deg"},
      {"canyon-rendered-noise", "windowed, 11.6 % flow noise"},
      {"canyon-ideal", "windowed, ideal sensor"}};
  std::vector<double> t;
  std::vector<std::vector<double>> wall, alt;
  std::vector<std::string> labels;
  for (const auto& [name, label] : runs) {
    auto c = ReadCsv(dir + "/" + name + "/trajectory.csv");
    if (t.empty()) t = c["t"];
    if (c["t"].size() != t.size()) throw std::runtime_error(name + ": another length");
    std::vector<double> w;
    for (double y : c["y"]) w.push_back(3.0 - std::abs(y));
    wall.push_back(w);
    alt.push_back(c["altitude"]);
    labels.push_back(label);
  }
  Write(wallflow::loop::DrawTimeSeries(t, wall, labels, {{1.0, "desired 1 m"}}, "nearer wall (m)",
                                       "canyon, both laws: distance to the nearer wall"),
        img + "/paper3d-canyon-wall-bands.png");
  Write(wallflow::loop::DrawTimeSeries(t, alt, labels, {{1.0, "desired 1 m"}}, "altitude (m)",
                                       "canyon, both laws: altitude above the floor"),
        img + "/paper3d-canyon-altitude-bands.png");
  return 0;
}
