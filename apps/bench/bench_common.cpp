#include "apps/bench/bench_common.hpp"

#include <chrono>
#include <random>

namespace epc::bench {

Context& ctx() {
  static Context c(ContextOptions::from_env());
  return c;
}

void run_graph(benchmark::State& state, Graph& g, double flops, double bytes) {
  g.run();  // warm-up: first replay pays for lazy driver work
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    g.run();
    auto t1 = std::chrono::steady_clock::now();
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  state.counters["GFLOP/s"] = benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GB/s"] = benchmark::Counter(bytes * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

namespace {
std::vector<float> random_values(int64_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> d(-1.f, 1.f);
  std::vector<float> v(static_cast<size_t>(n));
  for (float& f : v) f = d(rng);
  return v;
}
}  // namespace

void fill_random(Context& c, const Tensor& t, uint32_t seed) { t.upload(c, random_values(t.numel(), seed)); }

void fill_input(Graph& g, const Tensor& input, uint32_t seed) { g.set_input(input, random_values(input.numel(), seed)); }

}  // namespace epc::bench
