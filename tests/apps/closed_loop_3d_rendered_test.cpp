// The rendered sphere sensor (equirect -> dense flow -> gyro derotation -> sphere
// grids of B and P) against the ideal sphere sensor at matched poses, and the 3D
// closed loop flown on it in the built-in canyon.
#include "apps/sim/rendered_sphere_sensor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <tbb/global_control.h>

#include "render/ideal_sphere_sensor.h"
#include "apps/run/sim3d_run.h"
#include "control/terrain_follower.h"
#include "render/renderer.h"
#include "render/true_flow.h"
#include "vision/camera_model.h"
#include "vision/resampling.h"
#include "worlds/world.h"

namespace wallflow::loop {
namespace {

render::Scene SceneOf(const std::string& name) {
  worlds::World w = worlds::MakeBuiltinWorld(name);
  return render::Scene(std::move(w.meshes), std::move(w.materials));
}

// The 3D loop's defaults: 1 m/s, 50 Hz, desired 1 m from the wall and the ground.
ClosedLoop3DOptions CanyonOptions(double duration_s) {
  ClosedLoop3DOptions o;
  o.duration_s = duration_s;
  o.wall.mu_ref_per_s = 1.0;
  o.wall.steering_gain_per_s = 0.5;
  o.terrain.plane.mu_ref_per_s = 1.0;
  o.terrain.plane.steering_gain_per_s = 0.5;
  o.collision_radius_m = 0.2;
  return o;
}

// The canyon's start pose (1 m from the left wall, 1 m above the floor).
control::Vehicle3DState CanyonStart() {
  const worlds::World w = worlds::MakeBuiltinWorld("canyon");
  control::Vehicle3DState s;
  s.p_W = w.start.p_WB;
  s.yaw_rad = w.start.yaw_rad;
  return s;
}

struct Pose {
  Eigen::Vector3d p_W;
  double yaw, pitch, yaw_rate, pitch_rate;
};

// One rendered measurement of the step from pose q (its rates held over dt_s).
void MeasureStep(RenderedSphereSensor& rendered, const control::Vehicle3D& vehicle, const Pose& q,
                 double dt_s) {
  const control::Vehicle3DState s0{q.p_W, q.yaw, q.pitch};
  const control::Vehicle3DState s1 = vehicle.Step(s0, {q.yaw_rate, q.pitch_rate}, dt_s);
  const Eigen::Matrix3d R0 = control::Vehicle3D::Orientation_WB(s0);
  const Eigen::Matrix3d R1 = control::Vehicle3D::Orientation_WB(s1);
  Eigen::Isometry3d X0 = Eigen::Isometry3d::Identity(), X1 = X0;
  X0.linear() = R0;
  X0.translation() = s0.p_W;
  X1.linear() = R1;
  X1.translation() = s1.p_W;
  rendered.MeasureBetween(X0, X1, BodyRateBetween(R0, R1, dt_s), dt_s);
}

// The comparison below: the rendered flow is the finite motion over one 50 Hz step
// estimated by DIS on a 256 x 128 equirect (1.4 deg per pixel: a 1 m/s pass 1 m
// from a wall moves about 0.8 px per frame, and DIS's error on textured images is a
// few tenths of a pixel, docs/vision-accuracy.md), the ideal one the instantaneous
// translational flow. Per-sample errors are therefore large; the band integrals
// average 32 elevations and the commands depend on them only. Bounds:
// - flow: RMS difference over the samples valid in both, relative to the RMS ideal
//   flow, below kFlowRelRms = 0.5;
// - commanded yaw rate on straight steps: within kRateAbs = 0.25 rad/s (the ideal
//   commands there are 0.35-0.69 rad/s). Measured 0.02, 0.10 and 0.23 rad/s apart:
//   little margin on the third pose; docs/paper-3d.md says so. The rendered commands are
//   the smaller (DIS underestimates the small flow of far, blurred walls).
// - the commanded PITCH rate is not within that bound (not met, docs/paper-3d.md):
//   measured on the straight steps below 0.14, 0.56 and 0.01 rad/s apart (ideal 0.53,
//   0.19, 1.08); it is printed, not asserted. Not a bug of the P grid, the sky rule,
//   the gap filling or the pole rows (each replaced by the ideal in turn with the
//   former sensor settings, docs/paper-3d.md Section 9b;
//   PitchFrameFlowIsTheBodyFlowRotatedOntoP below): the rendered flow of the near wall
//   alone moved the pitch command by 0.13-0.30 rad/s, so no tighter bound is earned. With the sim's windowed bands
//   (45 / 30 deg, docs/paper-3d.md Section 7b; printed too) the pitch commands are
//   0.06, 0.22, 0.07 rad/s apart and the yaw commands 0.13, 0.06, 0.22: still no bound
//   asserted; the windows pay off in closed loop, not at single poses.
// - on turning steps (0.2-0.3 rad/s) the commands are NOT within any useful bound:
//   measured differences up to 0.6 rad/s (a 0.3 rad/s pitch rate doubled the yaw
//   command). The flow still passes kFlowRelRms; the band integrals are sensitive to
//   the derotated flow near the equirect's pole rows, which rotation about a
//   horizontal axis sweeps. docs/paper-3d.md reports this as not met.
constexpr double kFlowRelRms = 0.5;
constexpr double kRateAbs = 0.25;

TEST(RenderedSphereSensor, AgreesWithTheIdealSensorOnFlowAndCommandsAtMatchedPoses) {
  const render::Scene scene = SceneOf("canyon");
  RenderedSphereSensorParams rp;  // equirect:256x128, dis-fast, 64 x 32
  RenderedSphereSensor rendered(scene, rp);
  render::IdealSphereSensorParams ip;
  const render::IdealSphereSensor ideal_B(scene, ip);
  ip.R_BS = control::PitchFrame_R_BP();
  const render::IdealSphereSensor ideal_P(scene, ip);
  const ClosedLoop3DOptions o = CanyonOptions(1.0);
  const control::WallFollower3D wall(ideal_B.grid(), o.wall);
  const control::TerrainFollower terrain(ideal_P.grid(), o.terrain);
  // The windowed bands of docs/paper-3d.md Section 7b (the sim's defaults).
  ClosedLoop3DOptions ow = o;
  ow.wall.band_half_width_rad = Sim3DConfig{}.wall_band_rad;
  ow.terrain.plane.band_half_width_rad = Sim3DConfig{}.ground_band_rad;
  const control::WallFollower3D wall_w(ideal_B.grid(), ow.wall);
  const control::TerrainFollower terrain_w(ideal_P.grid(), ow.terrain);
  const double dt = 0.02, v = 1.0;
  const Pose poses[] = {
      // Straight steps (no body rotation over the step): flow and commands compared.
      {{-60, 2.0, 1.0}, 0.0, 0.0, 0.0, 0.0},         // the start: 1 m from wall and floor
      {{-60, 2.0, 1.0}, 0.25, 0.1, 0.0, 0.0},        // yawed and pitched
      {{-30, 1.6, 1.3}, -0.15, -0.05, 0.0, 0.0},
      // Turning steps: the flow only (see kRotatingCommands).
      {{-60, 2.0, 1.0}, 0.0, 0.0, 0.3, 0.0},
      {{-60, 2.0, 1.0}, 0.0, 0.0, 0.0, 0.3},
      {{-40, 1.5, 1.4}, 0.25, 0.1, 0.3, 0.0},        // turning away, climbing
      {{-20, 2.2, 0.8}, -0.2, -0.1, -0.2, 0.25},     // turning towards the wall, pitching up
  };
  std::mt19937_64 rng(1);
  for (const Pose& q : poses) {
    SCOPED_TRACE(testing::Message() << "pose " << q.p_W.transpose() << " yaw " << q.yaw);
    const control::Vehicle3DState s0{q.p_W, q.yaw, q.pitch};
    const control::Vehicle3D vehicle(v);
    MeasureStep(rendered, vehicle, q, dt);
    // The ideal flow at the midpoint of the step: the rendered one is the chord.
    const control::Vehicle3DState sm = vehicle.Step(s0, {q.yaw_rate, q.pitch_rate}, dt / 2);
    const Eigen::Matrix3d Rm = control::Vehicle3D::Orientation_WB(sm);
    const Eigen::Vector3d v_B(v, 0, 0);
    const auto mB = ideal_B.Measure(Rm, sm.p_W, v_B, rng);
    const auto mP = ideal_P.Measure(Rm, sm.p_W, v_B, rng);
    for (const auto& [name, est, ref] :
         {std::tuple{"B", &rendered.flow_B(), &mB.flow}, std::tuple{"P", &rendered.flow_P(), &mP.flow}}) {
      double err2 = 0, ref2 = 0;
      std::size_t n = 0, valid = 0;
      for (std::size_t k = 0; k < ref->flow_B.size(); ++k) {
        valid += est->valid[k] ? 1 : 0;
        if (!est->valid[k] || !ref->valid[k]) continue;
        err2 += (est->flow_B[k] - ref->flow_B[k]).squaredNorm();
        ref2 += ref->flow_B[k].squaredNorm();
        ++n;
      }
      ASSERT_GT(n, ref->flow_B.size() / 2) << name << ": most samples are measured";
      EXPECT_LT(std::sqrt(err2 / ref2), kFlowRelRms) << name << " frame, " << valid << " valid";
    }
    const control::Command3D wi = wall.Update(mB.flow), wr = wall.Update(rendered.flow_B());
    const control::Command3D ti = terrain.Update(mP.flow).plane, tr = terrain.Update(rendered.flow_P()).plane;
    const control::Command3D wiw = wall_w.Update(mB.flow), wrw = wall_w.Update(rendered.flow_B());
    const control::Command3D tiw = terrain_w.Update(mP.flow).plane,
                             trw = terrain_w.Update(rendered.flow_P()).plane;
    std::printf("rates %+.2f/%+.2f rad/s; full bands: yaw rendered %+.3f ideal %+.3f, pitch rendered "
                "%+.3f ideal %+.3f; windowed: yaw rendered %+.3f ideal %+.3f, pitch rendered %+.3f "
                "ideal %+.3f; ground rate full %.3f/%.3f windowed %.3f/%.3f (rendered/ideal)\n",
                q.yaw_rate, q.pitch_rate, wr.rate_rad_per_s, wi.rate_rad_per_s, tr.rate_rad_per_s,
                ti.rate_rad_per_s, wrw.rate_rad_per_s, wiw.rate_rad_per_s, trw.rate_rad_per_s,
                tiw.rate_rad_per_s, tr.mu_in_plane_per_s, ti.mu_in_plane_per_s,
                trw.mu_in_plane_per_s, tiw.mu_in_plane_per_s);
    if (q.yaw_rate != 0.0 || q.pitch_rate != 0.0) continue;
    ASSERT_TRUE(wi.flow_available && wr.flow_available);
    ASSERT_TRUE(ti.flow_available && tr.flow_available);
    EXPECT_NEAR(wr.rate_rad_per_s, wi.rate_rad_per_s, kRateAbs) << "yaw rate";
    std::printf("yaw rate: rendered %+.3f ideal %+.3f; pitch rate: rendered %+.3f ideal %+.3f rad/s\n",
                wr.rate_rad_per_s, wi.rate_rad_per_s, tr.rate_rad_per_s, ti.rate_rad_per_s);
  }
}

// The generated worlds' walls (docs/worlds.md: low-contrast, dark, fine or
// photographic textures, many close by) against the ideal sensor at matched poses:
// development worlds (seeds 1-3 of basins, 1-2 of canyons; never the test seeds),
// five straight 50 Hz steps at 1 m/s from each start, 1.5 m apart, yawed 0, -0.3,
// +0.3, -0.6, +0.6 rad. The wall law must get a command from the rendered sensor
// where it gets one from the ideal sensor, at >= 90 % of the poses (kGenMissingMax of
// 25), and commands near the ideal ones (kGenRateRms). With the former texture test
// (full resolution, 0.0453 px) and OpenCV's DIS preset, 11 of the 25 poses had no
// command (a near wall called textureless over a quarter of the azimuths leaves no
// complete quarter-turn set of bands) and the others were 0.71 rad/s RMS from the
// ideal; measured today: 1 (gen:canyons:1, yawed +0.6 rad: usable fraction 0) and
// 0.50 rad/s, the ideal commands' own RMS being about 0.7.
constexpr int kGenMissingMax = 2;
constexpr double kGenRateRms = 0.6;

TEST(RenderedSphereSensor, CommandsInGeneratedWorldsWhereverTheIdealSensorHasOne) {
  ClosedLoop3DOptions o = CanyonOptions(1.0);
  o.wall.band_half_width_rad = Sim3DConfig{}.wall_band_rad;
  int poses = 0, missing = 0;
  double sum_d2 = 0.0;
  for (const char* name : {"gen:basins:1", "gen:basins:2", "gen:basins:3", "gen:canyons:1",
                           "gen:canyons:2"}) {
    worlds::World w = worlds::LoadWorld(name);
    const Eigen::Vector3d p0 = w.start.p_WB;
    const double yaw0 = w.start.yaw_rad;
    const render::Scene scene(std::move(w.meshes), std::move(w.materials));
    RenderedSphereSensor rendered(scene, RenderedSphereSensorParams{});
    const render::IdealSphereSensor ideal(scene, {});
    const control::WallFollower3D wall(ideal.grid(), o.wall);
    std::mt19937_64 rng(1);
    const double turns[] = {0.0, -0.3, 0.3, -0.6, 0.6};
    for (int k = 0; k < 5; ++k) {
      const double yaw = yaw0 + turns[k];
      Eigen::Isometry3d X0 = Eigen::Isometry3d::Identity();
      X0.translate(p0 + 1.5 * k * Eigen::Vector3d(std::cos(yaw0), std::sin(yaw0), 0.0));
      X0.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
      Eigen::Isometry3d X1 = X0, Xm = X0;
      X1.translate(Eigen::Vector3d(0.02, 0, 0));  // 1 m/s over a 50 Hz step
      Xm.translate(Eigen::Vector3d(0.01, 0, 0));
      rendered.MeasureBetween(X0, X1, Eigen::Vector3d::Zero(), 0.02);
      const auto mi = ideal.Measure(Xm.linear(), Xm.translation(), Eigen::Vector3d(1, 0, 0), rng);
      const control::Command3D ci = wall.Update(mi.flow), cr = wall.Update(rendered.flow_B());
      if (!ci.flow_available) continue;
      ++poses;
      if (!cr.flow_available) {
        ++missing;
        std::printf("%s pose %d: no command (usable fraction %.3f, ideal %.3f)\n", name, k,
                    cr.usable_fraction, ci.usable_fraction);
        continue;
      }
      sum_d2 += (cr.rate_rad_per_s - ci.rate_rad_per_s) * (cr.rate_rad_per_s - ci.rate_rad_per_s);
    }
  }
  ASSERT_GE(poses, 20);
  const double rms = std::sqrt(sum_d2 / std::max(1, poses - missing));
  std::printf("generated worlds: %d poses, %d without a command, yaw rate %.3f rad/s RMS from the ideal\n",
              poses, missing, rms);
  EXPECT_LE(missing, kGenMissingMax);
  EXPECT_LT(rms, kGenRateRms);
}

// Under rotation, is the error derotation (or the step's lag) or the flow estimate?
// The same frames and the same resampler with its gyro derotation, fed with the
// renderer's true pixel flow of the step instead of DIS's: that route differs from the
// ideal midpoint flow only by the chord of a 0.006 rad step and bilinear sampling
// (kTrueRouteRelRms: measured 0.005-0.013 up to 0.8 rad/s), so derotation and timing
// are right if it stays small while the DIS route's error grows with the rotation
// (measured, printed: 0.14 straight, 0.29 yawing at 0.3 rad/s, 0.21 and 0.39 pitching
// at 0.3 and 0.8 rad/s; 0.36-0.67 near the poles). Compared on the samples valid in all
// three (the true route has no sky rule), separately near the equirect's poles
// (|b| > 60 deg), where rows are stretched and the rotation sweeps the flow fastest,
// so the true route's bilinear sampling errs more: measured 0.032 and 0.059 pitching
// at 0.3 and 0.8 rad/s (kTrueRoutePoleRelRms), 0.013 at most elsewhere.
constexpr double kTrueRouteRelRms = 0.03;
constexpr double kTrueRoutePoleRelRms = 0.08;

TEST(RenderedSphereSensor, UnderRotationTheDerotationIsRightAndTheErrorIsTheFlowEstimate) {
  const render::Scene scene = SceneOf("canyon");
  RenderedSphereSensorParams rp;
  RenderedSphereSensor rendered(scene, rp);
  render::IdealSphereSensorParams ip;
  const render::IdealSphereSensor ideal_B(scene, ip);
  const vision::CameraRig rig{vision::CameraModel::Parse(rp.camera), rp.R_BC};
  const render::RayTable rays(rig);
  vision::SphereResamplerParams sp;
  sp.n_azimuth = rp.n_azimuth;
  sp.n_elevation = rp.n_elevation;
  sp.min_support = rp.min_support;
  const vision::SphereResampler resampler(rig, sp);
  const double dt = 0.02, v = 1.0;
  const control::Vehicle3D vehicle(v);
  std::mt19937_64 rng(1);
  const Pose poses[] = {{{-60, 2.0, 1.0}, 0.0, 0.0, 0.0, 0.0},
                        {{-60, 2.0, 1.0}, 0.0, 0.0, 0.3, 0.0},
                        {{-60, 2.0, 1.0}, 0.0, 0.0, 0.0, 0.3},
                        {{-60, 2.0, 1.0}, 0.0, 0.0, 0.0, 0.8}};
  for (const Pose& q : poses) {
    const control::Vehicle3DState s0{q.p_W, q.yaw, q.pitch};
    const control::Vehicle3DState s1 = vehicle.Step(s0, {q.yaw_rate, q.pitch_rate}, dt);
    MeasureStep(rendered, vehicle, q, dt);
    const RenderedMeasurement& m = *rendered.last_image();
    Eigen::Isometry3d X0 = Eigen::Isometry3d::Identity(), X1 = X0;
    X0.linear() = control::Vehicle3D::Orientation_WB(s0);
    X0.translation() = s0.p_W;
    X1.linear() = control::Vehicle3D::Orientation_WB(s1);
    X1.translation() = s1.p_W;
    const vision::PixelFlow truth = render::ComputeTrueFlow(rays, m.frame0.depth_m, X0, X1, scene);
    const Eigen::Vector3d w_B = BodyRateBetween(X0.linear(), X1.linear(), dt);
    const control::SphereFlow via_true = resampler.Resample(truth, dt, w_B);
    const control::SphereFlow via_dis = resampler.Resample(m.pixel_flow, dt, m.gyro_w_WB_B);
    const control::Vehicle3DState sm = vehicle.Step(s0, {q.yaw_rate, q.pitch_rate}, dt / 2);
    const auto ideal = ideal_B.Measure(control::Vehicle3D::Orientation_WB(sm), sm.p_W,
                                       Eigen::Vector3d(v, 0, 0), rng);
    double e_true[2] = {0, 0}, e_dis[2] = {0, 0}, ref[2] = {0, 0};
    const control::SphereGrid& g = ideal.flow.grid;
    for (std::size_t j = 0; j < g.n_elevation(); ++j) {
      for (std::size_t i = 0; i < g.n_azimuth(); ++i) {
        const std::size_t k = g.index(i, j);
        if (!ideal.flow.valid[k] || !via_true.valid[k] || !via_dis.valid[k]) continue;
        const int r = std::abs(g.beta_rad(j)) > 60.0 * kPi / 180.0 ? 1 : 0;
        e_true[r] += (via_true.flow_B[k] - ideal.flow.flow_B[k]).squaredNorm();
        e_dis[r] += (via_dis.flow_B[k] - ideal.flow.flow_B[k]).squaredNorm();
        ref[r] += ideal.flow.flow_B[k].squaredNorm();
      }
    }
    for (int r = 0; r < 2; ++r) {
      const double t = std::sqrt(e_true[r] / ref[r]), d = std::sqrt(e_dis[r] / ref[r]);
      std::printf("yaw rate %.1f pitch rate %.1f rad/s, %s: relative RMS error true-flow route "
                  "%.3f, DIS route %.3f\n",
                  q.yaw_rate, q.pitch_rate, r ? "|b| > 60 deg" : "|b| <= 60 deg", t, d);
      EXPECT_LT(t, r ? kTrueRoutePoleRelRms : kTrueRouteRelRms)
          << "yaw rate " << q.yaw_rate << " pitch rate " << q.pitch_rate;
    }
  }
}

// The P-frame grid of the rendered sensor samples the camera through R_BC and
// control::PitchFrame_R_BP(); control::ResampleSphereFlow reaches P from the B grid by
// another route (grid-to-grid bilinear, its own rotation of the vectors). Agreement of
// the two rules out a sign or transpose error in the P grid's rotation, rays or flow
// vectors (such an error maps a sample onto another direction: the relative RMS
// difference is then of order 1 or more). The routes differ by the second bilinear
// interpolation on the 5.6 deg grid and by the sky and gap rules applied before vs
// after it; kRoutesRelRms = 0.25 is that allowance, kRoutesRate = 0.1 rad/s on the
// pitch command (measured 0.003-0.034 rad/s apart at 7 poses, against 0.19-0.60 rad/s between
// the rendered and the ideal command: the P grid is not where the gap comes from).
constexpr double kRoutesRelRms = 0.25;
constexpr double kRoutesRate = 0.1;

TEST(RenderedSphereSensor, PitchFrameFlowIsTheBodyFlowRotatedOntoP) {
  const render::Scene scene = SceneOf("canyon");
  RenderedSphereSensor rendered(scene, RenderedSphereSensorParams{});
  const control::TerrainFollower terrain(rendered.grid(), CanyonOptions(1.0).terrain);
  const Pose poses[] = {{{-60, 2.0, 1.0}, 0.0, 0.0, 0.0, 0.0},
                        {{-60, 2.0, 1.0}, 0.25, 0.1, 0.0, 0.0},
                        {{-20, 2.2, 0.8}, -0.2, -0.1, -0.2, 0.25}};
  const control::Vehicle3D vehicle(1.0);
  for (const Pose& q : poses) {
    SCOPED_TRACE(testing::Message() << "pose " << q.p_W.transpose() << " yaw " << q.yaw);
    MeasureStep(rendered, vehicle, q, 0.02);
    const control::SphereFlow via_B =
        control::ResampleSphereFlow(rendered.flow_B(), control::PitchFrame_R_BP(), rendered.grid());
    const control::SphereFlow& direct = rendered.flow_P();
    double err2 = 0, ref2 = 0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < direct.flow_B.size(); ++k) {
      if (!direct.valid[k] || !via_B.valid[k]) continue;
      err2 += (direct.flow_B[k] - via_B.flow_B[k]).squaredNorm();
      ref2 += via_B.flow_B[k].squaredNorm();
      ++n;
    }
    ASSERT_GT(n, direct.flow_B.size() / 2);
    EXPECT_LT(std::sqrt(err2 / ref2), kRoutesRelRms);
    const control::Command3D a = terrain.Update(direct).plane, b = terrain.Update(via_B).plane;
    ASSERT_TRUE(a.flow_available && b.flow_available);
    EXPECT_NEAR(a.rate_rad_per_s, b.rate_rad_per_s, kRoutesRate);
    std::printf("P direct vs via B: relative RMS %.3f, plane rate %+.3f vs %+.3f rad/s\n",
                std::sqrt(err2 / ref2), a.rate_rad_per_s, b.rate_rad_per_s);
  }
}

TEST(RenderedSphereSensor, SkySamplesAreValidZeroAndGapFillingOnlyFillsShortRuns) {
  const render::Scene scene = SceneOf("canyon");
  Eigen::Isometry3d X0 = render::BodyPose(Eigen::Vector3d(-60, 2.0, 1.0), 0.0);
  Eigen::Isometry3d X1 = render::BodyPose(Eigen::Vector3d(-59.98, 2.0, 1.0), 0.0);
  RenderedSphereSensorParams rp;
  RenderedSphereSensor sensor(scene, rp);
  sensor.MeasureBetween(X0, X1, Eigen::Vector3d::Zero(), 0.02);
  // Straight up from 1 m in an 8 m deep, 6 m wide, open canyon is sky.
  const control::SphereGrid& g = sensor.grid();
  const std::size_t top = g.index(0, g.n_elevation() - 1);
  EXPECT_EQ(sensor.flow_B().valid[top], 1);
  EXPECT_EQ(sensor.flow_B().flow_B[top].norm(), 0.0);
  const control::WallFollower3D wall(g, CanyonOptions(1).wall);
  EXPECT_TRUE(wall.Update(sensor.flow_B()).flow_available);

  // Gap filling turns invalid runs of at most max_gap_fraction of a column into
  // valid samples and leaves every other sample as it was.
  RenderedSphereSensorParams no_fill_params = rp;
  no_fill_params.max_gap_fraction = 0;
  RenderedSphereSensor no_fill(scene, no_fill_params);
  no_fill.MeasureBetween(X0, X1, Eigen::Vector3d::Zero(), 0.02);
  const auto max_run = static_cast<std::size_t>(rp.max_gap_fraction * g.n_elevation());
  for (std::size_t i = 0; i < g.n_azimuth(); ++i) {
    for (std::size_t j = 0; j < g.n_elevation(); ++j) {
      const std::size_t k = g.index(i, j);
      if (no_fill.flow_B().valid[k]) {
        EXPECT_EQ(sensor.flow_B().valid[k], 1);
        EXPECT_EQ(sensor.flow_B().flow_B[k], no_fill.flow_B().flow_B[k]);
        continue;
      }
      std::size_t end = j;  // the invalid run [j, end) of the unfilled column
      while (end < g.n_elevation() && !no_fill.flow_B().valid[g.index(i, end)]) ++end;
      const bool bounded = j > 0 || end < g.n_elevation();
      for (std::size_t m = j; m < end; ++m) {
        EXPECT_EQ(sensor.flow_B().valid[g.index(i, m)], end - j <= max_run && bounded ? 1 : 0)
            << "azimuth " << i << " elevation " << m;
      }
      j = end;
    }
  }
}

TEST(ClosedLoop3DRendered, ShortCanyonFlightKeepsItsClearance) {
  // 5 s from 1 m off the left wall and the floor: the vehicle is to stay clear of
  // both by at least half the desired 1 m, and never pass 2 m from the floor (the
  // analytic wall + ground cycle of docs/paper-3d.md spans [0.6, 1.55] m).
  const render::Scene scene = SceneOf("canyon");
  RenderedSphereSensor sensor(scene, RenderedSphereSensorParams{});
  const ClosedLoop3DResult r = RunClosedLoop3D(scene, sensor, CanyonStart(), CanyonOptions(5.0));
  EXPECT_EQ(r.collisions, 0u);
  EXPECT_GT(r.min_clearance_m, 0.5);
  ASSERT_EQ(r.samples.size(), 251u);
  std::size_t with_yaw = 0;
  for (const auto& f : r.samples) {
    EXPECT_LT(f.altitude_m, 2.0) << "t = " << f.t_s;
    with_yaw += f.wall.flow_available ? 1 : 0;
  }
  EXPECT_EQ(with_yaw, r.samples.size()) << "the wall law has a command at every step";
  EXPECT_GT(r.stage_times.render_ms, 0.0);
  EXPECT_GT(r.stage_times.flow_ms, 0.0);
}

TEST(ClosedLoop3DRendered, WindowedBandsFollowTheCanyonWallWithBothLaws) {
  // The sim's default windows (docs/paper-3d.md Section 7b), 15 s from the start. With the
  // paper's full bands this flight crosses the canyon at t = 8-12 s (nearer wall 3.0 m at
  // t = 11 s, Section 9b), so a wall band of [0.6, 1.3] m after 5 s tells them apart;
  // the windowed 60 s flight measured [0.81, 0.88] m from the wall and [0.87, 1.02] m
  // above the floor, the bounds leave room for the DIS error (Section 9b).
  const render::Scene scene = SceneOf("canyon");
  RenderedSphereSensor sensor(scene, RenderedSphereSensorParams{});
  ClosedLoop3DOptions o = CanyonOptions(15.0);
  o.wall.band_half_width_rad = Sim3DConfig{}.wall_band_rad;
  o.terrain.plane.band_half_width_rad = Sim3DConfig{}.ground_band_rad;
  const ClosedLoop3DResult r = RunClosedLoop3D(scene, sensor, CanyonStart(), o);
  EXPECT_EQ(r.collisions, 0u);
  ASSERT_EQ(r.samples.size(), 751u);
  for (const auto& f : r.samples) {
    if (f.t_s < 5.0) continue;
    const double wall_m = 3.0 - std::abs(f.state.p_W.y());
    EXPECT_GT(wall_m, 0.6) << "t = " << f.t_s;
    EXPECT_LT(wall_m, 1.3) << "t = " << f.t_s;
    EXPECT_GT(f.altitude_m, 0.6) << "t = " << f.t_s;
    EXPECT_LT(f.altitude_m, 1.3) << "t = " << f.t_s;
  }
}

TEST(ClosedLoop3DRendered, SameSeedGivesIdenticalTrajectoriesOnOneAndTwoThreads) {
  const render::Scene scene = SceneOf("canyon");
  RenderedSphereSensorParams rp;
  rp.image_noise_grey_levels = 2.0;
  rp.gyro_noise_rad_per_s = 0.01;
  rp.flow_noise_rel = 0.1;
  const auto fly = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    RenderedSphereSensor sensor(scene, rp);
    return RunClosedLoop3D(scene, sensor, CanyonStart(), CanyonOptions(1.0));
  };
  const ClosedLoop3DResult a = fly(1), b = fly(2);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    EXPECT_EQ(a.samples[k].state.p_W, b.samples[k].state.p_W) << k;
    EXPECT_EQ(a.samples[k].state.yaw_rad, b.samples[k].state.yaw_rad) << k;
    EXPECT_EQ(a.samples[k].state.pitch_rad, b.samples[k].state.pitch_rad) << k;
  }
}

TEST(RenderedSphereSensor, BadOptionsAreClearErrors) {
  const render::Scene scene = SceneOf("canyon");
  const auto expect_throw = [&](RenderedSphereSensorParams p, const char* what) {
    try {
      RenderedSphereSensor s(scene, p);
      ADD_FAILURE() << "no error for " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  RenderedSphereSensorParams p;
  p.camera = "equirect:0x0";
  expect_throw(p, "equirect");
  p = {};
  p.flow_method = "telepathy";
  expect_throw(p, "telepathy");
  p = {};
  p.n_azimuth = 30;
  expect_throw(p, "30");
  p = {};
  p.flow_noise_rad_per_s = 0.1;
  p.flow_noise_rel = 0.1;
  expect_throw(p, "noise");
  p = {};
  p.gyro_noise_rad_per_s = -1;
  expect_throw(p, "-1");

  Sim3DConfig c;
  c.sensor = "lidar";
  EXPECT_THROW(ValidateSim3DConfig(c), std::invalid_argument);
  c.sensor = "rendered";
  EXPECT_NO_THROW(ValidateSim3DConfig(c));
  c.camera = "cylinder:360";
  EXPECT_THROW(ValidateSim3DConfig(c), std::invalid_argument);
  c.camera = "equirect:256x128";
  c.flow_method = "telepathy";
  EXPECT_THROW(ValidateSim3DConfig(c), std::invalid_argument);
  c.flow_method = "dis-fast";
  c.flow_threads = 0;
  EXPECT_THROW(ValidateSim3DConfig(c), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::loop
