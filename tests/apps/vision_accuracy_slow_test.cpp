// Accuracy of every flow method through the rendered path (the tables of
// docs/vision-accuracy.md are this test's output): endpoint error against the
// renderer's true flow, and circle flow against the ideal sensor, in built-in
// worlds at three resolutions, with and without a yaw rate.
#include <gtest/gtest.h>

#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "render/ideal_sensor.h"
#include "apps/sim/rendered_sensor.h"
#include "render/renderer.h"
#include "render/true_flow.h"
#include "tests/apps/circle_compare.h"
#include "vision/flow_metrics.h"
#include "worlds/world.h"

namespace wallflow::loop {
namespace {

using rendered_test::Scenario;

double CircleRmsRel(const control::CircleFlow& measured, const control::CircleFlow& ideal,
                    double* valid_fraction) {
  const rendered_test::CircleComparison c = rendered_test::CompareCircleFlow(measured, ideal);
  *valid_fraction = c.valid_fraction;
  return c.rms_rel;
}

struct Case {
  const char* world;
  const char* camera;
  std::vector<const char*> methods;
  double band_half_height_deg = 0.0;  ///< Circle band: rows over +-this, 0 = horizon only.
  int band_rows = 1;
  bool look_left = false;             ///< Camera axis along body +y (a fisheye facing the wall).
};

/// R_BC of a camera whose optical axis +x_C is body +y (left), level.
Eigen::Matrix3d LookLeft() {
  Eigen::Matrix3d R_BC;
  R_BC.col(0) = Eigen::Vector3d(0, 1, 0);
  R_BC.col(1) = Eigen::Vector3d(-1, 0, 0);
  R_BC.col(2) = Eigen::Vector3d(0, 0, 1);
  return R_BC;
}

/// A test name from a case: world, camera spec, band and direction, e.g.
/// corridor_cylinder_360x48_60_band20deg_5rows (characters other than letters and
/// digits become '_', as GoogleTest names allow no others).
std::string CaseName(const Case& c) {
  std::string n = std::string(c.world) + "_" + c.camera;
  if (c.band_rows > 1) n += "_band" + std::to_string(static_cast<int>(c.band_half_height_deg)) + "deg_" +
                            std::to_string(c.band_rows) + "rows";
  if (c.look_left) n += "_left";
  for (char& ch : n) ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
  return n;
}

/// How GoogleTest prints a case (in --gtest_list_tests and failure messages).
void PrintTo(const Case& c, std::ostream* os) { *os << CaseName(c); }

class VisionAccuracy : public ::testing::TestWithParam<Case> {};

// Bounds: the target (circle RMS under 10 % of mean |flow|) for the
// best method at 512x256 in a textured world; every method must at least beat
// half the mean flow (a sanity bound: zero flow scores 100 %).
TEST_P(VisionAccuracy, Table) {
  const Case& c = GetParam();
  Scenario s(c.world);
  const Eigen::Isometry3d X0 = render::BodyPose(s.world.start.p_WB, s.world.start.yaw_rad);
  const Eigen::Vector3d v(1.0, 0.0, 0.0);
  constexpr double kDt_s = 0.05;
  render::IdealSensor2D ideal(s.scene, {80, 0.0, 0.0});
  std::mt19937_64 rng(1);
  const control::CircleFlow truth_circle = ideal.Measure(X0.linear(), X0.translation(), v, rng).flow;
  double best = INFINITY;
  for (const char* method : c.methods) {
    RenderedSensorParams p;
    p.camera = c.camera;
    p.flow_method = method;
    // A comparison of OpenCV's methods as they come, on the whole image (the EPE
    // columns are over every pixel): the presets, no row band.
    p.dis = {};
    p.flow_row_margin_px = -1;
    p.circle.band_half_height_rad = c.band_half_height_deg * kPi / 180.0;
    p.circle.band_rows = c.band_rows;
    if (c.look_left) p.R_BC = LookLeft();
    RenderedSensor2D sensor(s.scene, p);
    double rms[2], valid[2], epe_mean = 0, epe_seam = 0, ms = 0;
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector3d w(0.0, 0.0, k == 0 ? 0.0 : 0.5);
      const Eigen::Isometry3d X1 = RenderedSensor2D::MovedPose(X0, v, w, kDt_s);
      const auto m = sensor.Measure(X0, X1, w, kDt_s);
      rms[k] = CircleRmsRel(m.flow, truth_circle, &valid[k]);
      if (k == 0) {
        ms = m.flow_ms;
        const vision::PixelFlow truth =
            render::ComputeTrueFlow(sensor.renderer().rays(), m.frame0.depth_m, X0, X1, s.scene);
        // Where the truth is defined and the surface is textured (the textureless
        // mask), over the whole panorama including the seam columns.
        const cv::Mat mask = truth.valid & m.frame0.textured;
        epe_mean = vision::ComputeEndpointError(m.pixel_flow.flow_px_per_frame,
                                                truth.flow_px_per_frame, mask).mean_px;
        // The 8 columns either side of the seam alone.
        cv::Mat seam = cv::Mat::zeros(mask.size(), CV_8UC1);
        seam.colRange(0, 8).setTo(255);
        seam.colRange(mask.cols - 8, mask.cols).setTo(255);
        const auto e_seam = vision::ComputeEndpointError(m.pixel_flow.flow_px_per_frame,
                                                         truth.flow_px_per_frame, mask & seam);
        epe_seam = e_seam.count ? e_seam.mean_px : NAN;
      }
    }
    std::printf("| %s | %s%s | %s | %.3f | %.3f | %.1f %% | %.1f %% | %.0f %% | %.1f |\n", c.world,
                c.camera, c.band_rows > 1   ? (" band +-" + std::to_string(int(c.band_half_height_deg)) + " deg x" + std::to_string(c.band_rows)).c_str()
                : c.look_left ? " facing left"
                              : "",
                method, epe_mean, epe_seam, 100 * rms[0], 100 * rms[1], 100 * valid[0], ms);
    std::fflush(stdout);
    best = std::min(best, std::max(rms[0], rms[1]));
    EXPECT_LT(rms[0], 0.5) << method;
    EXPECT_LT(rms[1], 0.5) << method;
  }
  if (std::string(c.camera) == "equirect:512x256" && std::string(c.world) != "gaps") {
    EXPECT_LT(best, 0.10) << "best method, " << c.world;
  }
}

const std::vector<const char*> kAll = {"dis-ultrafast", "dis-fast", "dis-medium", "farneback",
                                       "pcaflow", "sparsetodense", "rlof", "deepflow", "tvl1"};
const std::vector<const char*> kFast = {"dis-ultrafast", "dis-fast", "dis-medium", "farneback",
                                        "sparsetodense"};

INSTANTIATE_TEST_SUITE_P(
    Worlds, VisionAccuracy,
    ::testing::Values(Case{"corridor", "equirect:256x128", kAll},
                      Case{"corridor", "equirect:512x256", kAll},
                      Case{"corridor", "equirect:1024x512", kFast},
                      Case{"corner_room", "equirect:256x128", kFast},
                      Case{"corner_room", "equirect:512x256", kFast},
                      Case{"corner_room", "equirect:1024x512", {"dis-ultrafast", "dis-fast", "dis-medium"}},
                      Case{"gaps", "equirect:512x256", kFast},
                      Case{"corridor", "cylinder:360x48:60", kFast},
                      Case{"corner_room", "cylinder:360x48:60", kFast},
                      Case{"corridor", "cylinder:360x48:60", kFast, 20.0, 5},
                      Case{"corner_room", "cylinder:360x48:60", kFast, 20.0, 5},
                      Case{"corridor", "fisheye:400x400:200:equidistant", kFast, 0.0, 1, true},
                      Case{"corridor", "fisheye:400x400:180:equisolid", {"dis-fast", "dis-medium"}, 0.0, 1, true}),
    [](const ::testing::TestParamInfo<Case>& p) { return CaseName(p.param); });

}  // namespace
}  // namespace wallflow::loop
