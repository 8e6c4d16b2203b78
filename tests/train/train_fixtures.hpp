#pragma once
// What the training tests share: fresh temporary folders, a small synthetic KITTI raw set, the
// micro configuration trained on it, and the bitwise comparison of two checkpoints.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "engine/checkpoint.hpp"
#include "engine/error.hpp"
#include "train/config.hpp"

namespace epc::train::test_fixtures {

namespace fs = std::filesystem;

inline fs::path temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("epc_test_train_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A small synthetic KITTI raw set (3 drives of 12 frames at 128x64), made once per process.
inline const fs::path& synthetic_data() {
  static const fs::path dir = [] {
    const fs::path d = temp_dir("data");
    const std::string cmd = std::string(EPC_SYNTH_EXE) + " --out " + d.string() +
                            " --width 128 --height 64 --sequences 3 --frames 12 --kitti2015-pairs 0 --ss 1 > /dev/null";
    if (std::system(cmd.c_str()) != 0) throw Error("epc-synth failed: " + cmd);
    return d;
  }();
  return dir;
}

inline TrainConfig micro_config() {
  TrainConfig c;
  c.model.height = 64;
  c.model.width = 128;
  c.model.depth_width = c.model.motion_width = c.model.flow_width = 0.25;
  c.model.min_depth = 0.5f;
  c.data.val_drives = {"2000_01_01/2000_01_01_drive_0003_sync"};
  c.data.val_frames = 2;
  c.data.threads = 1;
  for (StageConfig* s : {&c.depth_motion, &c.flow, &c.hmp_stage}) s->batch = 2;
  c.schedule.log_every = 5;
  c.schedule.validate_every = 1000;
  c.schedule.checkpoint_every = 1000;
  c.schedule.summary_png = false;
  return c;
}

// Every tensor of the two files, bitwise.
inline void expect_same_weights(const fs::path& a_file, const fs::path& b_file) {
  const SafeTensors a = read_safetensors(a_file);
  const SafeTensors b = read_safetensors(b_file);
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (const auto& [name, t] : a.tensors) {
    ASSERT_TRUE(b.tensors.count(name)) << name;
    ASSERT_EQ(t.data.size(), b.tensors.at(name).data.size()) << name;
    EXPECT_EQ(0, std::memcmp(t.data.data(), b.tensors.at(name).data.data(), t.data.size() * 4)) << name;
  }
}

}  // namespace epc::train::test_fixtures
