// `wallflow flow` end to end: on the Middlebury RubberWhale pair it writes a
// .flo whose endpoint error against the published ground truth is within
// OpenCV's own limit for the method, a colour picture and a summary; bad input
// gives one line naming the culprit, a non-zero exit and no output folder.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "render/image_io.h"
#include "vision/flow_metrics.h"

namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kData = std::string(WALLFLOW_SOURCE_DIR) + "/data/middlebury/RubberWhale/";

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

class FlowCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("wallflow_flow_e2e_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  int Run(const std::string& args) {
    const std::string cmd = std::string("'") + WALLFLOW_EXE + "' " + args + " > '" +
                            (dir_ / "stdout").string() + "' 2> '" + (dir_ / "stderr").string() +
                            "' < /dev/null";
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string Err() const { return Slurp(dir_ / "stderr"); }
  fs::path dir_;
};

TEST_F(FlowCli, MiddleburyPairWithinPublishedLimit) {
  const fs::path out = dir_ / "out";
  ASSERT_EQ(Run("flow --frames " + kData + "frame10.png " + kData + "frame11.png --method dis-fast --truth " +
                kData + "flow10.flo --out " + out.string()),
            0)
      << Err();
  ASSERT_TRUE(fs::exists(out / "flow.png"));
  const cv::Mat png = cv::imread((out / "flow.png").string());
  EXPECT_EQ(png.cols, 584);
  EXPECT_EQ(png.rows, 388);
  // Read the written file back and score it independently of the summary.
  const cv::Mat flow = wallflow::render::ReadFlo((out / "flow.flo").string());
  const cv::Mat truth = wallflow::render::ReadFlo(kData + "flow10.flo");
  const auto e = wallflow::vision::ComputeEndpointError(flow, truth);
  EXPECT_LE(e.rms_px, 0.74) << "OpenCV's published limit for DIS fast on RubberWhale";
  const auto summary = nlohmann::json::parse(Slurp(out / "summary.json"));
  EXPECT_EQ(summary["method"], "dis-fast");
  EXPECT_NEAR(summary["epe_rms_px"].get<double>(), e.rms_px, 1e-6);
}

TEST_F(FlowCli, BadInputNamesTheCulpritAndWritesNothing) {
  const fs::path out = dir_ / "out";
  EXPECT_NE(Run("flow --frames " + kData + "missing.png " + kData + "frame11.png --out " + out.string()), 0);
  EXPECT_THAT(Err(), HasSubstr("missing.png"));
  EXPECT_FALSE(fs::exists(out));
  std::ofstream(dir_ / "junk.png") << "not an image";
  EXPECT_NE(Run("flow --frames " + (dir_ / "junk.png").string() + " " + kData + "frame11.png --out " +
                out.string()),
            0);
  EXPECT_THAT(Err(), HasSubstr("junk.png"));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_NE(Run("flow --frames " + kData + "frame10.png " + kData + "frame11.png --method magic --out " +
                out.string()),
            0);
  EXPECT_THAT(Err(), HasSubstr("magic"));
  EXPECT_THAT(Err(), HasSubstr("dis-ultrafast"));
  EXPECT_FALSE(fs::exists(out));
  const std::string err = Err();
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

}  // namespace
