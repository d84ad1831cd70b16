// --config YAML and key=value: flattening, precedence order, and errors that
// name the file and line of an unknown or malformed setting.
#include "apps/cli/config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

namespace wallflow::loop {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

class ConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("wallflow_config_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    sub_ = app_.add_subcommand("sim");
    sub_->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    sub_->add_option("--config", config_);
    sub_->add_option("--speed", speed_);
    sub_->add_option("--start", start_);
    sub_->add_option("--flow-noise-rel", noise_);
    sub_->add_flag("--no-distance-control", flag_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const auto p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  void Parse(std::vector<std::string> args) {
    args = ExpandArguments(*sub_, args);
    args.insert(args.begin(), "sim");
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    app_.parse(reversed);
  }

  std::filesystem::path dir_;
  CLI::App app_;
  CLI::App* sub_ = nullptr;
  std::string config_, speed_, start_, noise_;
  bool flag_ = false;
};

TEST_F(ConfigTest, FileFlattensKeysListsAndLines) {
  const auto path = Write("a.yaml",
                          "speed: 2\n"
                          "start: [1, 2, 90deg]\n"
                          "flow_noise_rel: 0.116\n"
                          "no-distance-control: true\n");
  const auto e = ReadConfigFile(path);
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0].key, "speed");
  EXPECT_EQ(e[0].where, path + ":1");
  EXPECT_EQ(e[1].value, "1,2,90deg");
  EXPECT_EQ(e[2].key, "flow-noise-rel");  // '_' read as '-'
  EXPECT_EQ(e[3].where, path + ":4");
}

TEST_F(ConfigTest, CommandLineAndKeyValueWinOverFile) {
  const auto path = Write("b.yaml", "speed: 2\nstart: [1, 2, 3]\nno-distance-control: true\n");
  Parse({"--config", path, "--speed", "3", "start=4,5,6"});
  EXPECT_EQ(speed_, "3");
  EXPECT_EQ(start_, "4,5,6");
  EXPECT_TRUE(flag_);
}

TEST_F(ConfigTest, FileValuesApplyWhenNotOverridden) {
  const auto path = Write("c.yaml", "speed: 2.5\n");
  Parse({"--config=" + path});
  EXPECT_EQ(speed_, "2.5");
}

TEST_F(ConfigTest, UnknownKeyNamesFileAndLine) {
  const auto path = Write("d.yaml", "speed: 2\n\nsped: 3\n");
  try {
    Parse({"--config", path});
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr(path + ":3"));
    EXPECT_THAT(e.what(), HasSubstr("'sped'"));
  }
}

TEST_F(ConfigTest, UnknownKeyValueArgumentIsNamed) {
  try {
    Parse({"bogus=1"});
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("bogus=1"));
  }
}

TEST_F(ConfigTest, ValueOfAnOptionIsNotTakenForKeyValue) {
  // "--start a=b" must pass a=b as the value of --start, not as a setting.
  Parse({"--start", "a=b"});
  EXPECT_EQ(start_, "a=b");
}

TEST_F(ConfigTest, MalformedYamlNamesFileAndLine) {
  const auto path = Write("e.yaml", "speed: 2\nstart: [1, 2\n");
  try {
    ReadConfigFile(path);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr(path + ":"));
    EXPECT_THAT(e.what(), HasSubstr("malformed YAML"));
  }
}

TEST_F(ConfigTest, MissingFileAndNonMappingAreErrors) {
  EXPECT_THROW(ReadConfigFile((dir_ / "none.yaml").string()), std::runtime_error);
  const auto path = Write("f.yaml", "- 1\n- 2\n");
  EXPECT_THROW(ReadConfigFile(path), std::runtime_error);
  const auto flag = Write("g.yaml", "no-distance-control: maybe\n");
  EXPECT_THROW(Parse({"--config", flag}), std::invalid_argument);
}

TEST(ConfigEmpty, EmptyFileSetsNothing) {
  const auto p = std::filesystem::temp_directory_path() / "wallflow_empty_config.yaml";
  std::ofstream(p) << "";
  EXPECT_TRUE(ReadConfigFile(p.string()).empty());
  std::filesystem::remove(p);
}

}  // namespace
}  // namespace wallflow::loop
