// Not a test: writes random-weight checkpoints for timing epc-infer (docs/infer.md):
//   EPC_INFER_BENCH_DIR=runs/bench build/tests/test_infer --gtest_also_run_disabled_tests
//       --gtest_filter='*WriteBenchmarkCheckpoints'
// -> full.safetensors (every width 1, trained at 832x256) and tiny.safetensors (widths 0.25, 384x128).
#include <gtest/gtest.h>

#include <cstdlib>

#include "tests/infer/infer_test_util.hpp"

namespace epc::infer {
namespace {

TEST(InferBench, DISABLED_WriteBenchmarkCheckpoints) {
  const char* dir = std::getenv("EPC_INFER_BENCH_DIR");
  if (!dir) GTEST_SKIP() << "set EPC_INFER_BENCH_DIR";
  std::filesystem::create_directories(dir);
  nets::ModelConfig full;
  full.width = 832;
  full.height = 256;
  test::make_checkpoint(std::filesystem::path(dir) / "full.safetensors", full);
  nets::ModelConfig tiny = test::tiny_config();
  tiny.width = 384;
  tiny.height = 128;
  test::make_checkpoint(std::filesystem::path(dir) / "tiny.safetensors", tiny);
}

}  // namespace
}  // namespace epc::infer
