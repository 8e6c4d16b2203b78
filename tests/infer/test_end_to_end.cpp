// The command lines together: epc-synth -> epc-infer -> epc-eval, on synthetic KITTI-layout data
// and on the real KITTI frames in ../shared/data: every prediction file decodes, and each
// evaluation prints its table and writes its JSON (a random-weight checkpoint: the numbers are
// not the point, the file contract between the two programs is).
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "data/kitti_io.hpp"
#include "tests/infer/infer_test_util.hpp"

namespace fs = std::filesystem;

namespace epc::infer {
namespace {

#if defined(EPC_INFER_EXE) && defined(EPC_EVAL_EXE) && defined(EPC_SYNTH_EXE)

std::string slurp(const fs::path& f) {
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs a command line with validation on; returns the exit status and stdout + stderr.
std::pair<int, std::string> run(const std::string& cmd, const fs::path& log) {
  const int status = std::system(("EPC_VALIDATION=1 " + cmd + " >'" + log.string() + "' 2>&1").c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128, slurp(log)};
}

TEST(EndToEnd, SyntheticAndRealKittiThroughInferAndEval) {
  const test::TempDir dir("e2e");
  const fs::path ckpt = test::make_checkpoint(dir / "tiny.safetensors");
  const fs::path synth = dir / "synth";
  auto [rc, out] = run(std::string(EPC_SYNTH_EXE) + " --out '" + synth.string() +
                           "' --width 128 --height 64 --sequences 1 --frames 4 --kitti2015-pairs 3 --ss 1",
                       dir / "synth.log");
  ASSERT_EQ(rc, 0) << out;

  struct Case {
    std::string name;
    fs::path gt;
    std::string extra_infer, extra_eval;
    size_t frames;
  };
  const fs::path shared = EPC_SHARED_DATA_DIR;
  const fs::path real_calib = shared / "kitti2015_tiny" / "calib_cam_to_cam_2011_09_26.txt";
  const std::vector<Case> cases = {
      {"synthetic", synth / "kitti2015" / "training", "", "", 3},
      {"real", shared / "kitti2015_tiny" / "training", " --calib '" + real_calib.string() + "'",
       " --calib '" + real_calib.string() + "' --allow-missing", 4},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path pred = dir / ("pred_" + c.name);
    std::tie(rc, out) = run(std::string(EPC_INFER_EXE) + " -q -c '" + ckpt.string() + "' -i '" + c.gt.string() +
                                "' --type kitti2015 -o '" + pred.string() + "'" + c.extra_infer,
                            dir / ("infer_" + c.name + ".log"));
    ASSERT_EQ(rc, 0) << out;
    // The files of the contract decode, at the ground truth's resolution.
    size_t depths = 0;
    for (const auto& e : fs::directory_iterator(pred / "depth")) {
      const std::string key = e.path().stem().string();
      const auto size = data::read_png_size(c.gt / "image_2" / (key + ".png"));
      const data::ScalarMap d = data::read_kitti_scalar_png(e.path());
      EXPECT_EQ(d.width, size[0]);
      EXPECT_EQ(d.height, size[1]);
      // Flow outputs exist for frames with a successor (000046 of the real sample has none).
      const bool has_next = fs::exists(c.gt / "image_2" / (key.substr(0, key.size() - 3) + "_11.png"));
      EXPECT_EQ(fs::exists(pred / "flow" / (key + ".png")), has_next) << key;
      if (has_next) {
        EXPECT_EQ(data::read_kitti_flow_png(pred / "flow" / (key + ".png")).width, size[0]);
      }
      EXPECT_EQ(data::read_kitti_scalar_png(pred / "disp" / (key + ".png")).width, size[0]);
      ++depths;
    }
    EXPECT_EQ(depths, c.frames);

    const std::vector<std::pair<std::string, std::string>> evals = {
        {"depth --split kitti2015" + c.extra_eval, "Abs Rel"},
        {std::string("sceneflow") + (c.name == "real" ? " --allow-missing" : ""), "D1-bg"},
        {std::string("seg") + (c.name == "real" ? " --allow-missing" : ""), "mean IoU"},
    };
    for (const auto& [args, header] : evals) {
      SCOPED_TRACE(args);
      const fs::path json = dir / ("eval_" + c.name + "_" + args.substr(0, args.find(' ')) + ".json");
      std::tie(rc, out) = run(std::string(EPC_EVAL_EXE) + " " + args + " --gt '" + c.gt.string() + "' --pred '" +
                                  pred.string() + "' --json '" + json.string() + "'",
                              dir / "eval.log");
      ASSERT_EQ(rc, 0) << out;
      EXPECT_NE(out.find(header), std::string::npos) << out;
      EXPECT_NO_THROW(nlohmann::json::parse(slurp(json))) << slurp(json);
    }
  }
}

#endif

}  // namespace
}  // namespace epc::infer
