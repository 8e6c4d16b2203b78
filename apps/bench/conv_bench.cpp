// conv2d benchmarks: each case records one pass of one convolution (forward, backward data
// or backward weight) on its own through ops::detail::conv2d_pass, so that the time is that
// pass's kernels only (for backward weight: the split-K kernel and its reduction), never a
// difference of two graphs. Inputs are random; GFLOP/s counts 2 * MACs of the convolution.
// The kernels are those of the context's kernel variant (the device's default, or forced
// with EPC_KERNELS=lanes8|tiled|generic); the label names the variant, kernel and tile.
//
//   epc-bench --benchmark_filter=conv2d --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//   EPC_KERNELS=tiled epc-bench --benchmark_filter='conv2d_fwd/3x3_64-64/4x128x416'

#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "apps/bench/bench_common.hpp"
#include "engine/ops/conv2d.hpp"
#include "engine/ops/conv_transpose2d.hpp"

namespace epc::bench {
namespace {

using ops::Conv2dParams;
using ops::detail::Conv2dPass;

struct ConvCase {
  const char* label;  // e.g. "3x3_64-64/4x64x208"
  int64_t N, C, H, W, OC, K;
  Conv2dParams p;
};

const ConvCase kCases[] = {
    {"3x3_64-64/4x64x208", 4, 64, 64, 208, 64, 3, Conv2dParams::square(1, 1)},
    {"3x3_64-64/4x128x416", 4, 64, 128, 416, 64, 3, Conv2dParams::square(1, 1)},
    {"3x3_32-32/4x128x416", 4, 32, 128, 416, 32, 3, Conv2dParams::square(1, 1)},
    {"7x7s2_3-32/4x128x416", 4, 3, 128, 416, 32, 7, Conv2dParams::square(2, 3)},
    // Small channel counts of the tiny (width 0.25) networks, 256x128 training crops.
    {"3x3_8-8/4x128x256", 4, 8, 128, 256, 8, 3, Conv2dParams::square(1, 1)},
    {"3x3_16-16/4x64x128", 4, 16, 64, 128, 16, 3, Conv2dParams::square(1, 1)},
    {"3x3_32-2/4x128x256", 4, 32, 128, 256, 2, 3, Conv2dParams::square(1, 1)},  // prediction head
    {"3x3_81-32/4x32x64", 4, 81, 32, 64, 32, 3, Conv2dParams::square(1, 1)},    // PWC estimator, 1/4 res
    {"7x7s2_3-8/4x128x256", 4, 3, 128, 256, 8, 7, Conv2dParams::square(2, 3)},
    // conv_transpose2d k4 s2 16->8 (output 4x8x128x256) as the conv2d it is the transpose
    // of: its forward is this conv's bwd_data pass, its input gradient this conv's forward.
    {"4x4s2_8-16/4x128x256", 4, 8, 128, 256, 16, 4, Conv2dParams::square(2, 1)},
    // Small FlowNet (width 0.25, 384x128): the 1/4-resolution estimator's densest layer, its
    // flow prediction head, the context network's, the upsampling of the 1/32 features (as
    // this conv's bwd_data) and the pyramid's first layer.
    {"3x3_205-32/4x32x96", 4, 205, 32, 96, 32, 3, Conv2dParams::square(1, 1)},
    {"3x3_205-2/4x32x96", 4, 205, 32, 96, 2, 3, Conv2dParams::square(1, 1)},
    {"3x3_8-2/4x32x96", 4, 8, 32, 96, 2, 3, Conv2dParams::square(1, 1)},
    {"4x4s2_2-221/4x16x48", 4, 2, 16, 48, 221, 4, Conv2dParams::square(2, 1)},
    {"3x3s2_3-4/4x128x384", 4, 3, 128, 384, 4, 3, Conv2dParams::square(2, 1)},
};

// "<variant>: <kernel and tile>", e.g. "lanes8: direct q2 r4 p16 sg4", "tiled: tiled bm64 bn128 bk8 t8x8".
std::string variant_label(Context& c, Conv2dPass pass, const Shape& xs, const Shape& ws, const Conv2dParams& p) {
  return std::string(kernel_variant_name(c.kernel_variant())) + ": " + ops::detail::conv2d_variant(c, pass, xs, ws, p);
}


double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void bench_pass(benchmark::State& state, const ConvCase& k, Conv2dPass pass) {
  Context& c = ctx();
  const Shape xs{k.N, k.C, k.H, k.W}, ws{k.OC, k.C, k.K, k.K};
  const Shape ys = ops::conv2d_output_shape(xs, ws, k.p);
  // EPC_NET_PROFILE set: every dispatch timed, the per-op table of the last replay printed.
  const bool profile = std::getenv("EPC_NET_PROFILE") != nullptr;
  Graph g(c, GraphOptions{profile});
  ops::detail::Conv2dPassArgs a;
  double bytes = 0;
  auto tensor = [&](const Shape& s, const char* name, uint32_t seed) {
    Tensor t = g.alloc(s, name);
    fill_random(c, t, seed);
    bytes += double(t.bytes());
    return t;
  };
  switch (pass) {
    case Conv2dPass::Forward:
      a.x = tensor(xs, "x", 1);
      a.w = tensor(ws, "w", 2);
      a.b = tensor(Shape{k.OC}, "b", 3);
      a.out = tensor(ys, "y", 4);
      break;
    case Conv2dPass::BackwardData:
      a.dy = tensor(ys, "dy", 1);
      a.w = tensor(ws, "w", 2);
      a.out = tensor(xs, "dx", 3);
      break;
    case Conv2dPass::BackwardWeight:
      a.dy = tensor(ys, "dy", 1);
      a.x = tensor(xs, "x", 2);
      a.out = tensor(ws, "dw", 3);
      break;
    case Conv2dPass::BackwardBias:
      a.dy = tensor(ys, "dy", 1);
      a.out = tensor(Shape{k.OC}, "db", 2);
      break;
  }
  ops::detail::conv2d_pass(g, pass, xs, ws, k.p, a);
  const double macs = double(ys.numel()) * double(k.C * k.K * k.K);
  const double flops = pass == Conv2dPass::BackwardBias ? double(ys.numel()) : 2 * macs;
  state.SetLabel(variant_label(c, pass, xs, ws, k.p));
  // Besides wall time, the process's CPU time per replay (all driver threads): on a shared
  // machine the wall time of a CPU device swings with other load much more than this does.
  const double cpu0 = cpu_seconds();
  run_graph(state, g, flops, bytes);
  const double replays = double(state.iterations()) + 1;  // run_graph replays once to warm up
  state.counters["cpu_ms"] = (cpu_seconds() - cpu0) / replays * 1e3;
  if (profile) std::fprintf(stderr, "%s", Recorder::format_profile(g.profile()).c_str());
}

// The decoders' upconvolution: kernel 4, stride 2, padding 1, 64 -> 32 channels, output
// 4x32x128x416, through the public op (bias included). GFLOP/s counts 2 * MACs.
void bench_conv_transpose(benchmark::State& state) {
  Context& c = ctx();
  Graph g(c);
  Tensor x = g.alloc(Shape{4, 64, 64, 208}, "x"), w = g.alloc(Shape{64, 32, 4, 4}, "w"), b = g.alloc(Shape{32}, "b");
  for (const auto& [t, seed] : {std::pair{x, 1u}, std::pair{w, 2u}, std::pair{b, 3u}}) fill_random(c, t, seed);
  const Tensor y = ops::conv_transpose2d(g, x, w, b, ops::ConvTranspose2dParams::square(2, 1));
  const double macs = double(x.numel()) * 32.0 * 16.0;
  // Its forward is the backward-data pass of the conv2d it transposes (x [4,32,128,416], w).
  state.SetLabel(variant_label(c, Conv2dPass::BackwardData, y.shape(), w.shape(), Conv2dParams::square(2, 1)));
  run_graph(state, g, 2 * macs, double(x.bytes() + w.bytes() + b.bytes() + y.bytes()));
}

// EPC_CONV_CASE="N,C,H,W,OC,K,stride,pad[,dilation]" adds the case "custom" (any layer of a
// profile), e.g. EPC_CONV_CASE=4,205,32,96,32,3,1,1 epc-bench --benchmark_filter=custom
std::vector<ConvCase> all_cases() {
  std::vector<ConvCase> cases(std::begin(kCases), std::end(kCases));
  const char* e = std::getenv("EPC_CONV_CASE");
  if (!e || !*e) return cases;
  long long n, ch, h, w, oc, k;
  int stride, pad, dilation = 1;
  if (std::sscanf(e, "%lld,%lld,%lld,%lld,%lld,%lld,%d,%d,%d", &n, &ch, &h, &w, &oc, &k, &stride, &pad, &dilation) < 8) {
    std::fprintf(stderr, "epc-bench: EPC_CONV_CASE wants N,C,H,W,OC,K,stride,pad[,dilation], not '%s'\n", e);
    std::exit(2);
  }
  static std::string label;
  label = "custom/" + std::to_string(k) + "x" + std::to_string(k) + "s" + std::to_string(stride) + "d" +
          std::to_string(dilation) + "_" + std::to_string(ch) + "-" + std::to_string(oc) + "/" + std::to_string(n) +
          "x" + std::to_string(h) + "x" + std::to_string(w);
  Conv2dParams p = Conv2dParams::square(stride, pad);
  p.dilation_h = p.dilation_w = dilation;
  cases.push_back({label.c_str(), n, ch, h, w, oc, k, p});
  return cases;
}

const int kRegistered = [] {
  const std::pair<const char*, Conv2dPass> passes[] = {{"conv2d_fwd/", Conv2dPass::Forward},
                                                       {"conv2d_bwd_data/", Conv2dPass::BackwardData},
                                                       {"conv2d_bwd_weight/", Conv2dPass::BackwardWeight}};
  static const std::vector<ConvCase> cases = all_cases();
  for (const ConvCase& k : cases)
    for (const auto& [prefix, pass] : passes)
      benchmark::RegisterBenchmark((std::string(prefix) + k.label).c_str(),
                                   [&k, pass = pass](benchmark::State& s) { bench_pass(s, k, pass); })
          ->UseManualTime()
          ->Unit(benchmark::kMillisecond)
          ->Repetitions(5)
          ->MinTime(0.3);
  benchmark::RegisterBenchmark("conv2d_bwd_bias/3x3_64-64/4x64x208",
                               [](benchmark::State& s) { bench_pass(s, kCases[0], Conv2dPass::BackwardBias); })
      ->UseManualTime()
      ->Unit(benchmark::kMillisecond)
      ->Repetitions(5)
      ->MinTime(0.3);
  benchmark::RegisterBenchmark("conv_transpose2d_fwd/4x4s2_64-32/4x32x128x416", bench_conv_transpose)
      ->UseManualTime()
      ->Unit(benchmark::kMillisecond)
      ->Repetitions(5)
      ->MinTime(0.3);
  return 0;
}();

}  // namespace
}  // namespace epc::bench
