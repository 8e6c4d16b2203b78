// The two inference graphs of epc-infer (infer/graphs.hpp) on the demo's model (configs/
// tiny.yaml: widths 0.25, 256x128) with random weights, batch 1: one replay per iteration,
// host packing and read-back included, file decoding and writing not (epc-infer runs those on
// threads of their own). ms per frame of epc-infer's device work = depth + pair.
#include <chrono>
#include <memory>
#include <random>
#include <vector>

#include "apps/bench/bench_common.hpp"
#include "infer/graphs.hpp"
#include "nets/model.hpp"

namespace epc::bench {
namespace {

nets::ModelConfig tiny_model() {
  nets::ModelConfig c;
  c.height = 128;
  c.width = 256;
  c.depth_width = c.motion_width = c.flow_width = 0.25;
  c.min_depth = 0.5f;
  return c;
}

std::vector<float> random_values(size_t n, uint32_t seed, float lo, float hi) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  return v;
}

template <class Run>
void time_replays(benchmark::State& state, Run run) {
  run();  // warm-up
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    run();
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
}

void BM_InferDepth(benchmark::State& state) {
  nets::Model model(ctx(), tiny_model());
  model.init(1);
  const infer::InferenceNets nets(ctx(), model);
  infer::DepthGraph graph(ctx(), nets, 1);
  const infer::NetImage image = random_values(size_t(3 * 128 * 256), 1, 0.0f, 1.0f);
  time_replays(state, [&] { benchmark::DoNotOptimize(graph.run({&image})); });
}

void BM_InferPair(benchmark::State& state) {
  nets::Model model(ctx(), tiny_model());
  model.init(1);
  const infer::InferenceNets nets(ctx(), model);
  infer::PairGraph graph(ctx(), nets, 1);
  const size_t plane = 128 * 256;
  const infer::NetImage a = random_values(3 * plane, 2, 0.0f, 1.0f), b = random_values(3 * plane, 3, 0.0f, 1.0f),
                        p = random_values(3 * plane, 4, 0.0f, 1.0f);
  data::Map d0(256, 128, 1), d1(256, 128, 1);
  d0.data = random_values(plane, 5, 5.0f, 50.0f);
  d1.data = random_values(plane, 6, 5.0f, 50.0f);
  infer::PairFrame f;
  f.image_t = &a;
  f.image_next = &b;
  f.image_prev = &p;
  f.depth_t = &d0;
  f.depth_next = &d1;
  f.k = {120.0, 120.0, 127.5, 63.5};
  time_replays(state, [&] { benchmark::DoNotOptimize(graph.run({f})); });
}

BENCHMARK(BM_InferDepth)->Name("infer/depth_graph/tiny_256x128_b1")->UseManualTime()->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)->Repetitions(3);
BENCHMARK(BM_InferPair)->Name("infer/pair_graph/tiny_256x128_b1")->UseManualTime()->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)->Repetitions(3);

}  // namespace
}  // namespace epc::bench
