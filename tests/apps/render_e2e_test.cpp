// `wallflow render` end to end: outputs for a pose pair and a trajectory,
// textured OBJ and glTF files written here render with their textures, and bad
// input fails with one line and leaves no output folder.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "render/image_io.h"

namespace fs = std::filesystem;

namespace {

fs::path Scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("wallflow_render_e2e_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir.parent_path());
  return dir;
}

struct Result {
  int exit_code;
  std::string err;
};

Result RunRender(const std::string& args, const fs::path& log_dir) {
  fs::create_directories(log_dir);
  const fs::path err = log_dir / "stderr.txt";
  const std::string cmd = std::string(WALLFLOW_EXE) + " render " + args + " > " +
                          (log_dir / "stdout.txt").string() + " 2> " + err.string();
  const int status = std::system(cmd.c_str());
  std::ifstream in(err);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WEXITSTATUS(status), ss.str()};
}

int Lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

cv::Mat Checker(int n, int square) {
  cv::Mat img(n, n, CV_8UC3);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      img.at<cv::Vec3b>(r, c) = ((r / square + c / square) % 2) ? cv::Vec3b(240, 240, 240) : cv::Vec3b(15, 15, 15);
  return img;
}

std::string Base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8 | (unsigned char)bytes[i + 2];
    out += {k[v >> 18], k[(v >> 12) & 63], k[(v >> 6) & 63], k[v & 63]};
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = (unsigned char)bytes[i] << 16;
    out += {k[v >> 18], k[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == bytes.size()) {
    const unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8;
    out += {k[v >> 18], k[(v >> 12) & 63], k[(v >> 6) & 63], '='};
  }
  return out;
}

/// An OBJ quad at x = 3 (y in [-1, 1], z in [0, 2]) facing the origin, with a
/// material whose diffuse map is `texture_file`.
void WriteObj(const fs::path& dir, const std::string& texture_file) {
  fs::create_directories(dir);
  std::ofstream(dir / "wall.mtl") << "newmtl checker\nKd 1 1 1\nmap_Kd " << texture_file << "\n";
  std::ofstream(dir / "wall.obj") << "mtllib wall.mtl\n"
                                  << "v 3 1 0\nv 3 -1 0\nv 3 -1 2\nv 3 1 2\n"
                                  << "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                  << "usemtl checker\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
}

/// The same quad as a glTF 2.0 file with its buffer and its PNG texture
/// embedded as data URIs.
void WriteGltf(const fs::path& path) {
  fs::create_directories(path.parent_path());
  const float pos[12] = {3, 1, 0, 3, -1, 0, 3, -1, 2, 3, 1, 2};
  // glTF's uv origin is the image's top-left.
  const float uv[8] = {0, 1, 1, 1, 1, 0, 0, 0};
  const unsigned short idx[6] = {0, 1, 2, 0, 2, 3};
  std::string buf(reinterpret_cast<const char*>(pos), sizeof pos);
  buf.append(reinterpret_cast<const char*>(uv), sizeof uv);
  buf.append(reinterpret_cast<const char*>(idx), sizeof idx);
  std::vector<uchar> png;
  cv::imencode(".png", Checker(64, 8), png);
  const std::string png_b64 = Base64(std::string(png.begin(), png.end()));
  std::ofstream out(path);
  out << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
      << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"indices":2,"material":0}]}],)"
      << R"("materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}],)"
      << R"("textures":[{"source":0}],"images":[{"uri":"data:image/png;base64,)" << png_b64 << R"("}],)"
      << R"("buffers":[{"byteLength":)" << buf.size() << R"(,"uri":"data:application/octet-stream;base64,)"
      << Base64(buf) << R"("}],)"
      << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":32},)"
      << R"({"buffer":0,"byteOffset":80,"byteLength":12}],)"
      << R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[3,-1,0],"max":[3,1,2]},)"
      << R"({"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"},)"
      << R"({"bufferView":2,"componentType":5123,"count":6,"type":"SCALAR"}]})";
}

/// The wall spans +-18 degrees of azimuth and elevation ahead of a camera at
/// (0, 0, 1): in a 128x64 equirect, columns and rows within ~6 of the centre.
void ExpectTexturedWallAhead(const fs::path& out) {
  const cv::Mat img = cv::imread((out / "image.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty());
  double lo, hi;
  cv::minMaxLoc(img(cv::Rect(59, 27, 10, 10)), &lo, &hi);
  EXPECT_GT(hi - lo, 80.0) << "the checkerboard must show";
  const cv::Mat textured = cv::imread((out / "textured.png").string(), cv::IMREAD_GRAYSCALE);
  EXPECT_EQ(textured.at<uchar>(32, 64), 255);
  EXPECT_EQ(textured.at<uchar>(5, 5), 0);  // Sky.
}

TEST(RenderE2e, PosePairWritesImageDepthFlowAndMasks) {
  const fs::path out = Scratch("pair");
  const Result r = RunRender("--world corner_room --camera equirect:128x64 --pose 6,1,1,180deg "
                       "--velocity 1 --dt 0.1 --out " + out.string(), out.parent_path() / "pair_log");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"image.png", "depth.exr", "flow.flo", "valid.png", "textured.png"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  const cv::Mat flow = wallflow::render::ReadFlo((out / "flow.flo").string());
  EXPECT_EQ(flow.size(), cv::Size(128, 64));
  const cv::Mat depth = wallflow::render::ReadDepthExr((out / "depth.exr").string());
  const cv::Mat valid = cv::imread((out / "valid.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(valid.size(), cv::Size(128, 64));
  // Camera 1 m from the south wall (y = 0), heading west (180 deg): the wall is
  // on the left, straight left is azimuth +90 deg = column 32, horizon row ~32.
  EXPECT_NEAR(depth.at<float>(32, 32), 1.0f / std::cos(0.5 * M_PI / 64), 0.01f);
  EXPECT_TRUE(std::isinf(depth.at<float>(1, 64))) << "no ceiling: sky above";
  EXPECT_EQ(valid.at<uchar>(32, 32), 255);
  // Moving forward 0.1 m, the wall point 1 m to the left drifts backwards by
  // atan(0.1) ~ 0.1 rad of azimuth (anticlockwise), and u = W/2 (1 - alpha/pi)
  // falls by W/(2 pi) x 0.1 ~ 2 columns.
  const cv::Vec2f f = flow.at<cv::Vec2f>(32, 32);
  EXPECT_NEAR(f[0], -0.1 * 128 / (2 * M_PI), 0.1);
  EXPECT_NEAR(f[1], 0.0, 0.05);
}

TEST(RenderE2e, TrajectoryRendersNumberedFrames) {
  const fs::path out = Scratch("traj");
  fs::create_directories(out.parent_path() / "traj_in");
  const fs::path csv = out.parent_path() / "traj_in" / "trajectory.csv";
  std::ofstream(csv) << "t,x,y,z,yaw,q,mu,theta_r,clearance\n"
                     << "0,6,1,1,3.14159,0,0,0,1\n0.1,5.9,1,1,3.14159,0,0,0,1\n0.2,5.8,1.01,1,3.1,0,0,0,1\n";
  const Result r = RunRender("--world corner_room --camera cylinder:96x24:60 --trajectory " + csv.string() +
                       " --out " + out.string(), out.parent_path() / "traj_log");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (int k = 0; k < 3; ++k) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "_%06d", k);
    EXPECT_TRUE(fs::exists(out / (std::string("image") + buf + ".png"))) << k;
    EXPECT_TRUE(fs::exists(out / (std::string("depth") + buf + ".exr"))) << k;
    EXPECT_EQ(fs::exists(out / (std::string("flow") + buf + ".flo")), k < 2) << k;
  }
}

TEST(RenderE2e, TexturedObjAndGltfRenderWithTheirTextures) {
  const fs::path base = Scratch("meshes");
  WriteObj(base / "obj", "checker.png");
  cv::imwrite((base / "obj" / "checker.png").string(), Checker(64, 8));
  WriteGltf(base / "gltf" / "wall.gltf");
  for (const fs::path& mesh : {base / "obj" / "wall.obj", base / "gltf" / "wall.gltf"}) {
    const fs::path out = base / ("out_" + mesh.extension().string().substr(1));
    const Result r = RunRender("--world " + mesh.string() + " --camera equirect:128x64 --pose 0,0,1,0 --grey --out " +
                             out.string(), base / "log");
    ASSERT_EQ(r.exit_code, 0) << mesh << ": " << r.err;
    ExpectTexturedWallAhead(out);
  }
}

TEST(RenderE2e, MissingTextureFailsUnlessAllowed) {
  const fs::path base = Scratch("missing");
  WriteObj(base, "nowhere.png");
  const fs::path out = base / "out";
  Result r = RunRender("--world " + (base / "wall.obj").string() + " --camera equirect:64x32 --pose 0,0,1,0 --out " +
                     out.string(), base / "log");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("nowhere.png"), std::string::npos) << r.err;
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_FALSE(fs::exists(out));
  r = RunRender("--allow-missing-textures --world " + (base / "wall.obj").string() +
              " --camera equirect:64x32 --pose 0,0,1,0 --out " + out.string(), base / "log");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "image.png"));
}

TEST(RenderE2e, BadInputFailsWithOneLineAndNoOutputFolder) {
  const fs::path base = Scratch("bad");
  struct Case { std::string args, culprit; };
  const std::vector<Case> cases = {
      {"--camera equirect:0x64 --pose 6,1,1,0", "equirect:0x64"},
      {"--camera equirect:99999x64 --pose 6,1,1,0", "99999"},
      {"--camera fisheye:64x64:180:fancy --pose 6,1,1,0", "fancy"},
      {"--camera equirect:64x32 --pose 6,1,nan,0", "nan"},
      {"--camera equirect:64x32 --pose 6,1,1", "--pose"},
      {"--camera equirect:64x32 --pose 6,1,1,0 --velocity 1 --pose2 6,1,1,0", "--pose2"},
      {"--camera equirect:64x32 --world no_such_world --pose 6,1,1,0", "no_such_world"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const fs::path out = base / ("out" + std::to_string(i++));
    const Result r = RunRender(c.args + " --out " + out.string(), base / "log");
    EXPECT_NE(r.exit_code, 0) << c.args;
    EXPECT_EQ(Lines(r.err), 1) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find(c.culprit), std::string::npos) << c.args << ": " << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
  // Nothing half-written left next to --out either.
  for (const auto& entry : fs::directory_iterator(base)) {
    EXPECT_EQ(entry.path().filename().string().rfind("out", 0), std::string::npos) << entry.path();
  }
}

}  // namespace
