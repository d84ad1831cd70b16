// `wallflow video` end to end on a clip made with our own renderer: a forward
// pinhole camera flies down the built-in corridor at 1 m/s with a known,
// varying yaw rate; the frames are written as a lossless video and the yaw rate
// as a gyro CSV (columns in a permuted, signed axis order, on a clock shifted
// by a known offset). RunVideo must find the offset, and its q must agree with
// the rendered sensor's q (apps/sim/rendered_sensor.h, exact rotation between
// the same two poses) frame pair by frame pair.
#include "apps/run/video_run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include <fmt/format.h>

#include "apps/sim/rendered_sensor.h"
#include "apps/io/video_reader.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "worlds/world.h"

namespace wallflow::loop {
namespace {

namespace fs = std::filesystem;

constexpr double kFps = 30.0;
constexpr int kFrames = 75;               // 2.5 s
constexpr double kSpeed_m_per_s = 1.0;
constexpr double kTrueOffset_s = 0.2371;  // Log time minus video time.
constexpr double kGyroRate_hz = 400.0;
const char* const kCamera = "pinhole:320x240:110";
const char* const kAxes = "y,-z,-x";      // Column c0 = +y_C rate, c1 = -z_C, c2 = -x_C.

/// Yaw rate (rad/s) at video time t: two incommensurate tones, so that the
/// offset has a single best value.
double YawRate(double t) { return 0.6 * std::sin(2 * M_PI * 0.7 * t) + 0.35 * std::sin(2 * M_PI * 1.9 * t + 1.0); }
/// Its integral from 0.
double Yaw(double t) {
  return 0.6 / (2 * M_PI * 0.7) * (1 - std::cos(2 * M_PI * 0.7 * t)) +
         0.35 / (2 * M_PI * 1.9) * (std::cos(1.0) - std::cos(2 * M_PI * 1.9 * t + 1.0));
}

struct Clip {
  std::vector<Eigen::Isometry3d> X_WB;  ///< Pose at each frame.
};

class VideoSynthetic : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("wallflow_video_synth_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(VideoSynthetic, RecoversTheOffsetAndAgreesWithTheRenderedSensor) {
  worlds::World world = worlds::MakeBuiltinWorld("corridor");
  const Eigen::Vector3d p0 = world.start.p_WB - Eigen::Vector3d(0, 0.25, 0);  // Corridor centre line.
  const render::Scene scene(std::move(world.meshes), std::move(world.materials));
  const vision::CameraRig rig{vision::CameraModel::Parse(kCamera)};
  const render::Renderer renderer(scene, rig);

  // Poses: heading Yaw(t), position integrated with 1 ms midpoint steps (the
  // comparison below uses the same poses, so only their plausibility matters).
  std::vector<Eigen::Isometry3d> X_WB;
  Eigen::Vector3d p = p0;
  double t = 0;
  for (int k = 0; k < kFrames; ++k) {
    const double tk = k / kFps;
    while (t < tk - 1e-12) {
      const double h = std::min(1e-3, tk - t);
      const double yaw_mid = Yaw(t + h / 2);
      p += kSpeed_m_per_s * h * Eigen::Vector3d(std::cos(yaw_mid), std::sin(yaw_mid), 0);
      t += h;
    }
    X_WB.push_back(render::BodyPose(p, Yaw(tk)));
  }

  // The clip: grey frames, lossless (FFV1 in AVI keeps the 1/30 s time base exactly).
  const std::string video = (dir_ / "clip.avi").string();
  {
    VideoWriterFile w(video, "FFV1", kFps, cv::Size(rig.model.width(), rig.model.height()), false);
    for (const auto& X : X_WB) w.Write(renderer.Render(X).grey);
    w.Close();
  }
  // The gyro log, in the permuted axes, on the shifted clock, from before the first frame.
  const vision::GyroAxisMap map = vision::GyroAxisMap::Parse(kAxes);
  const std::string gyro = (dir_ / "gyro.csv").string();
  {
    std::ofstream f(gyro);
    f << "t_s,c0,c1,c2\n";
    for (int i = 0; i <= static_cast<int>((kFrames / kFps + 0.8) * kGyroRate_hz); ++i) {
      const double t_log = i / kGyroRate_hz;
      const Eigen::Vector3d raw = map.M_C_raw.transpose() * Eigen::Vector3d(0, 0, YawRate(t_log - kTrueOffset_s));
      f << fmt::format("{:.9f},{:.9g},{:.9g},{:.9g}\n", t_log, raw.x(), raw.y(), raw.z());
    }
  }

  VideoConfig c;
  c.video = video;
  c.camera = kCamera;
  c.gyro = gyro;
  c.gyro_axes = kAxes;
  c.flow_method = "dis-medium";
  c.offset_search_s = 0.5;
  c.overlay = false;
  c.progress = false;
  c.follower.distance_control = false;
  OutputDir out(dir_ / "out");
  const VideoResult r = RunVideo(c, out);
  out.Commit();
  ASSERT_EQ(r.steps.size(), static_cast<std::size_t>(kFrames - 1));

  // The offset: a frame interval is 33 ms; an error of e shifts the gyro window
  // by e and leaves a rotation of about e |dw/dt| (up to ~7 rad/s^2 here) in the
  // flow. The rotation fits see parallax of the walls too, which biases them
  // but does not move with the yaw rate's phase; 3 ms is a tenth of a frame.
  constexpr double kOffsetTol_s = 0.003;
  std::printf("offset %.5f s (true %.5f), gyro explains %.3f of the flow, rotation %.3f -> %.3f rad/s\n",
              r.offset.offset_s, kTrueOffset_s, r.offset.explained_fraction, r.rms_rotation_before_rad_per_s,
              r.rms_rotation_after_rad_per_s);
  EXPECT_NEAR(r.offset.offset_s, kTrueOffset_s, kOffsetTol_s);

  // The reference: the rendered sensor on the same two poses with the exact
  // rotation between them (a yaw of Yaw(t1) - Yaw(t0) over dt), the same camera,
  // flow method, bearings and controller (stepped over the pairs as the run steps it).
  RenderedSensorParams rp;
  rp.camera = kCamera;
  rp.flow_method = c.flow_method;
  rp.circle = c.circle;
  RenderedSensor2D sensor(scene, rp);
  control::WallController2D controller(control::PresetParams(c.preset, c.follower));
  double sq = 0, ref_sq = 0, worst = 0;
  int compared = 0;
  for (int k = 1; k < kFrames; ++k) {
    const double dt = 1.0 / kFps;
    const Eigen::Vector3d w(0, 0, (Yaw(k * dt) - Yaw((k - 1) * dt)) / dt);
    const RenderedMeasurement m = sensor.Measure(X_WB[k - 1], X_WB[k], w, dt);
    const control::Command2D ref = controller.Step(m.flow, w.z(), 1.0, dt).command;
    const control::Command2D& got = r.steps[static_cast<std::size_t>(k - 1)].command;
    EXPECT_NEAR(r.steps[static_cast<std::size_t>(k - 1)].gyro_w_WB_B.z(), w.z(), 0.02) << "pair " << k;
    const double d = got.q - ref.q;
    sq += d * d;
    ref_sq += ref.q * ref.q;
    worst = std::max(worst, std::abs(d));
    ++compared;
  }
  const double rms = std::sqrt(sq / compared), ref_rms = std::sqrt(ref_sq / compared);
  std::printf("q: RMS difference %.4f rad/s, worst %.4f, RMS of the reference q %.4f rad/s over %d pairs\n", rms,
              worst, ref_rms, compared);
  // The two differ only by the gyro (interpolated from 400 Hz samples, on the
  // estimated offset) against the exact rotation: the derotation error is
  // ~ |dw/dt| x offset error ~ 0.02 rad/s at most, a few % of the flow on the
  // bearings. 10 % of the RMS reference q covers it with margin.
  constexpr double kQRelTol = 0.10;
  EXPECT_LT(rms, kQRelTol * ref_rms);
  // Derotation with the gyro removes most of the rotation the flow shows.
  EXPECT_GT(r.rotation_reduction_factor, 2.0);
  // The camera model is the renderer's own, so the flow's rotation scale is the
  // gyro's on the one axis the clip turns about (yaw), up to the fits' bias from
  // the walls' parallax and the flow (0.97 measured; 10 % allowed); the gyro
  // reads exactly 0 about the other two, which the per-axis scale leaves
  // undetermined.
  std::printf("flow/gyro scale %.4f, per axis %.4f %.4f %.4f\n", r.flow_to_gyro_scale,
              r.flow_to_gyro_scale_C.x(), r.flow_to_gyro_scale_C.y(), r.flow_to_gyro_scale_C.z());
  EXPECT_TRUE(std::isnan(r.flow_to_gyro_scale_C.x()));
  EXPECT_TRUE(std::isnan(r.flow_to_gyro_scale_C.y()));
  EXPECT_NEAR(r.flow_to_gyro_scale_C.z(), 1.0, 0.1);
}

}  // namespace
}  // namespace wallflow::loop
