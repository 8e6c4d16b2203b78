// The fixed cost of one dispatch: a recorded graph of N tiny fill.comp dispatches, per
// dispatch; and of one transfer command (ops::fill, vkCmdFillBuffer) for comparison.
#include "apps/bench/bench_common.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/elementwise.hpp"

namespace epc::bench {
namespace {

// One workgroup of fill.comp over a 4-float tensor.
void fill_dispatch(Graph& g, const Tensor& t, float value) {
  const struct { uint32_t n; float value; } push{uint32_t(t.numel()), value};
  g.rec().dispatch("fill.comp", g.ctx().kernels().get("fill", 1), {{t, Access::Write}}, push, {1, 1, 1});
}

void BM_EmptyDispatch(benchmark::State& state) {
  const int n = int(state.range(0));
  Graph g(ctx());
  // Independent tensors, so no barrier separates the dispatches.
  std::vector<Tensor> ts;
  for (int i = 0; i < n; ++i) {
    std::string name = "t";  // (not "t" + to_string: GCC 12 -Wrestrict false positive)
    name += std::to_string(i);
    ts.push_back(g.alloc(Shape{4}, name));
  }
  for (const Tensor& t : ts) fill_dispatch(g, t, 1.0f);
  run_graph(state, g, 0, 16.0 * n);
  state.counters["us/dispatch"] =
      benchmark::Counter(double(n) * 1e-6, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_EmptyDispatch)->Name("dispatch/empty")->Arg(256)->UseManualTime()->Unit(benchmark::kMillisecond);

// The same with a barrier between every pair (a dependent chain).
void BM_ChainedDispatch(benchmark::State& state) {
  const int n = int(state.range(0));
  Graph g(ctx());
  Tensor t = g.alloc(Shape{4}, "t");
  for (int i = 0; i < n; ++i) fill_dispatch(g, t, float(i));
  run_graph(state, g, 0, 16.0 * n);
  state.counters["us/dispatch"] =
      benchmark::Counter(double(n) * 1e-6, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ChainedDispatch)->Name("dispatch/chained")->Arg(256)->UseManualTime()->Unit(benchmark::kMillisecond);

// The same chain as transfer commands (ops::fill): no shader, no worker thread on lavapipe.
void BM_ChainedFill(benchmark::State& state) {
  const int n = int(state.range(0));
  Graph g(ctx());
  Tensor t = g.alloc(Shape{4}, "t");
  for (int i = 0; i < n; ++i) ops::fill(g, t, float(i));
  run_graph(state, g, 0, 16.0 * n);
  state.counters["us/command"] =
      benchmark::Counter(double(n) * 1e-6, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ChainedFill)->Name("dispatch/chained_fill_commands")->Arg(256)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace epc::bench
