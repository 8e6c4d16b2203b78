// One whole training step per stage (networks, losses, backward, Adam: the recorded StageGraph
// that epc-train replays), on random images at the small CPU size (width 0.25, 384x128) and
// the paper's (full width, 832x256; batches of configs/kitti.yaml: 4, flow 8, hmp 4).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>

#include "apps/bench/bench_common.hpp"
#include "engine/error.hpp"
#include "engine/memory.hpp"
#include "engine/optim.hpp"
#include "nets/model.hpp"
#include "train/stage_graph.hpp"

namespace epc::bench {
namespace {

using train::Stage;

struct StepSize {
  double width;
  int64_t h, w;
  bool paper;
};
const StepSize kSmallStep{0.25, 128, 384, false}, kPaperStep{1.0, 256, 832, true};

train::TrainConfig step_config(const StepSize& s) {
  train::TrainConfig c;
  c.model.height = s.h;
  c.model.width = s.w;
  c.model.depth_width = c.model.motion_width = c.model.flow_width = s.width;
  c.depth_motion.batch = 4;
  c.flow.batch = s.paper ? 8 : 4;
  c.hmp_stage.batch = 4;
  return c;
}

data::Batch random_batch(const train::TrainConfig& c, int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const size_t img = size_t(n) * 3 * size_t(c.model.height * c.model.width);
  auto image = [&] {
    std::vector<float> v(img);
    for (float& f : v) f = u(rng);
    return v;
  };
  data::Batch b;
  b.n = n;
  b.height = int(c.model.height);
  b.width = int(c.model.width);
  b.target = image();
  b.sources = {image(), image()};
  b.stereo = image();
  b.target_plain = b.target;
  b.sources_plain = b.sources;
  b.stereo_plain = b.stereo;
  for (int i = 0; i < n; ++i) {  // KITTI-like intrinsics and baseline
    const float w = float(c.model.width), h = float(c.model.height);
    b.intrinsics.insert(b.intrinsics.end(), {0.58f * w, 1.92f * h, 0.5f * w, 0.5f * h});
    b.stereo_tx.push_back(0.54f);
    b.flipped.push_back(0);
    b.indices.push_back(size_t(i));
    b.ids.push_back("random_" + std::to_string(i));
  }
  return b;
}

void BM_TrainStep(benchmark::State& state, Stage stage, StepSize size) {
  Context& c = ctx();
  try {
    const train::TrainConfig config = step_config(size);
    c.allocator().reset_peak();
    const auto before = c.allocator().stats().in_use;
    nets::Model model(c, config.model);
    model.init(1);
    const train::StageSpec& spec = train::stage_spec(stage);
    Adam adam(train::parameters(model, spec.trains), {train::stage_config(config, stage).lr});
    // EPC_NET_PROFILE set: every dispatch is timed and the per-op table of the last step printed
    // (epc-train --profile's table, without the loader's threads on the same cores).
    const bool profile = std::getenv("EPC_NET_PROFILE") != nullptr;
    auto step = std::make_unique<train::StageGraph>(c, model, config, spec, adam,
                                                    train::StageGraphOptions{.profile = profile});
    step->set_batch(random_batch(config, train::stage_config(config, stage).batch, 7));
    step->run();  // warm-up
    for (auto _ : state) {
      const auto t0 = std::chrono::steady_clock::now();
      step->run();
      state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    if (profile) std::fprintf(stderr, "%s", Recorder::format_profile(step->profile()).c_str());
    state.counters["peak_MiB"] = double(c.allocator().stats().peak_in_use - before) / double(1 << 20);
  } catch (const Error& e) {
    state.SkipWithError(e.what());
  }
}

const bool registered = [] {
  for (Stage s : {Stage::DepthMotion, Stage::Flow, Stage::Hmp})
    for (auto [label, size] :
         {std::pair<const char*, StepSize>{"small_384x128", kSmallStep}, {"paper_832x256", kPaperStep}}) {
      const std::string name = std::string("train_step/") + train::stage_name(s) + "/" + label;
      benchmark::RegisterBenchmark(name.c_str(), BM_TrainStep, s, size)
          ->UseManualTime()
          ->Unit(benchmark::kMillisecond)
          ->MinTime(0.5)  // as many replays as fit: one on a CPU device, many on a GPU
          ->Repetitions(size.paper ? 1 : 3);
    }
  return true;
}();

}  // namespace
}  // namespace epc::bench
