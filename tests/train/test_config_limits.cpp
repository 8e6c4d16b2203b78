// Config files declaring absurd sizes or holding raw bytes (fuzz/yaml_config.cpp, fuzz/model_json.cpp):
// each is an epc::Error naming the file, before the expansion is built.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "engine/error.hpp"
#include "train/config.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;

fs::path write_config(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("epc_test_config_limits_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary | std::ios::trunc) << text;
  return dir / name;
}

std::string config_error(const fs::path& f) {
  try {
    (void)read_config(f);
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << f << " was accepted";
  return {};
}

TEST(ConfigLimits, AnAliasBombIsRejectedBeforeItExpands) {
  // Nine levels of ten aliases each name 10^9 values in 300 bytes.
  std::string text = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 10; ++i) {
    const std::string prev = "*a" + std::to_string(i - 1);
    text += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) text += (k ? ", " : "") + prev;
    text += "]\n";
  }
  const fs::path f = write_config("bomb.yaml", text);
  const std::string msg = config_error(f);
  EXPECT_NE(msg.find(f.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("more than 100000 values once aliases are expanded"), std::string::npos) << msg;
}

TEST(ConfigLimits, AFloatBeyondFloatRangeIsAnErrorNotUndefined) {
  const fs::path f = write_config("lr.yaml", "stages:\n  flow:\n    lr: 1.0e+300\n");
  const std::string msg = config_error(f);
  EXPECT_NE(msg.find(f.string() + ":3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'stages.flow.lr' is out of the range of a 32-bit float (got 1e+300)"), std::string::npos) << msg;
}

TEST(ConfigLimits, RawBytesOfKeysAndValuesAreQuotedEscaped) {
  const fs::path key = write_config("key.yaml", "\"na\\x1bme\": 1\n");
  std::string msg = config_error(key);
  EXPECT_NE(msg.find("'na\\x1bme' is not a known setting"), std::string::npos) << msg;
  const fs::path value = write_config("value.yaml", "data:\n  format: \"kitti\\x07\"\n");
  msg = config_error(value);
  EXPECT_NE(msg.find("(got 'kitti\\x07')"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\x07'), std::string::npos) << msg;
}

TEST(ConfigLimits, ABaseNameTooLongForTheFileSystemIsAnError) {
  // is_regular_file without an error_code threw std::filesystem::filesystem_error here.
  const fs::path f = write_config("long.yaml", "base: " + std::string(5000, 'b') + ".yaml\n");
  const std::string msg = config_error(f);
  EXPECT_NE(msg.find("is not a file"), std::string::npos) << msg;
}

}  // namespace
}  // namespace epc::train
