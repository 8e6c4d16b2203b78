// Flow-network ops: correlation (cost volume), grid_sample / flow_warp, resize, avg_pool.
// "GB/s" is effective bandwidth: every input read once plus every output written once (the
// gradient passes: upstream gradient and forward inputs read once, gradients written once).
// The cases record the context's kernel variant (EPC_KERNELS=lanes8 | tiled | generic, default
// the device's); the correlation and flow_warp cases also exist with a /lanes8, /tiled and
// /generic suffix that records that variant, so that one run compares them.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <optional>
#include <random>

#include "apps/bench/bench_common.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/batch_norm.hpp"
#include "engine/ops/correlation.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/pool.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/resize.hpp"
#include "engine/ops/warp.hpp"

namespace epc::bench {
namespace {

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// run_graph plus cpu_ms, the process CPU time per replay (all lavapipe threads): on a shared,
// busy machine it is disturbed less than wall time (on an idle one it is ~2x the wall time).
void run_timed(benchmark::State& state, Graph& g, double flops, double bytes) {
  const double c0 = cpu_seconds();
  run_graph(state, g, flops, bytes);
  state.counters["cpu_ms"] = 1e3 * (cpu_seconds() - c0) / double(state.iterations() + 1);
}

// A smooth, realistic flow field: a zoom about the centre plus a gentle swirl, up to ~10 px,
// with fractional parts everywhere.
void fill_flow(Context& c, const Tensor& flow) {
  const auto s = flow.shape();
  std::vector<float> v(size_t(flow.numel()));
  for (int64_t n = 0; n < s[0]; ++n)
    for (int64_t y = 0; y < s[2]; ++y)
      for (int64_t x = 0; x < s[3]; ++x) {
        const double u = (double(x) - 0.5 * double(s[3])) / double(s[3]), w = (double(y) - 0.5 * double(s[2])) / double(s[2]);
        v[size_t(((n * 2) * s[2] + y) * s[3] + x)] = float(8.0 * u + 2.0 * std::sin(6.0 * w) + 0.3 * double(n));
        v[size_t(((n * 2 + 1) * s[2] + y) * s[3] + x)] = float(4.0 * w + 1.5 * std::cos(5.0 * u) - 0.2 * double(n));
      }
  flow.upload(c, v);
}

// Backward cases record forward + loss + backward in one graph (the wall time covers all of
// it); bwd_ms is the median over 5 profiled replays of the op's own backward dispatches
// (names starting with `prefix`, plus the fill that zeroes the warp's fixed-point
// accumulator), from the timestamp queries.
void report_backward(benchmark::State& state, Graph& g, const std::string& prefix) {
  std::vector<double> ms;
  for (int r = 0; r < 5; ++r) {
    g.run();
    double t = 0;
    for (const auto& row : g.profile())
      if (row.op.rfind(prefix, 0) == 0 || row.op == "fill") t += row.ms;
    ms.push_back(t);
  }
  std::sort(ms.begin(), ms.end());
  state.counters["bwd_ms"] = ms[2];
  if (std::getenv("EPC_FLOW_PROFILE"))  // per-dispatch times of the last replay
    for (const auto& row : g.profile())
      std::fprintf(stderr, "  %-40s %3zu calls %8.3f ms\n", row.op.c_str(), row.calls, row.ms);
}

// Forward cases: with EPC_FLOW_PROFILE set, the graph is profiled and the per-dispatch times
// of the last replay are printed.
GraphOptions forward_options() { return GraphOptions{std::getenv("EPC_FLOW_PROFILE") != nullptr}; }
void report_forward(Graph& g) {
  if (!std::getenv("EPC_FLOW_PROFILE")) return;
  g.run();
  for (const auto& row : g.profile())
    std::fprintf(stderr, "  %-40s %3zu calls %8.3f ms\n", row.op.c_str(), row.calls, row.ms);
}

// Records with kernel variant v (unset: the context's) while alive; the recorded graph keeps its
// kernels afterwards. A variant the device cannot run skips the case.
class RecordWith {
 public:
  RecordWith(benchmark::State& state, std::optional<KernelVariant> v) : saved_(ctx().kernel_variant()) {
    if (!v) return;
    const auto ok = ctx().supported_kernel_variants();
    if (std::find(ok.begin(), ok.end(), *v) == ok.end()) {
      state.SkipWithError((std::string("kernel variant ") + kernel_variant_name(*v) + " unsupported here").c_str());
      skip_ = true;
      return;
    }
    ctx().set_kernel_variant(*v);
  }
  ~RecordWith() { ctx().set_kernel_variant(saved_); }
  RecordWith(const RecordWith&) = delete;
  RecordWith& operator=(const RecordWith&) = delete;
  bool skip() const { return skip_; }

 private:
  KernelVariant saved_;
  bool skip_ = false;
};

Tensor seeded_loss(Graph& g, const Tensor& y) {
  Tensor w = g.alloc(y.shape(), "dy");
  fill_random(g.ctx(), w, 99);
  return ops::sum(g, ops::mul(g, y, w));
}

// --- load-path probe (shaders/grid_sample_probe.comp) --------------------------------------
// 4x32x128x416 floats in, the same out; MODE as in the shader. GB/s counts one read and one
// write per float, whatever the taps.
void BM_Probe(benchmark::State& state, uint32_t mode) {
  Graph g(ctx());
  const Shape s{4, 32, 128, 416};
  Tensor x = g.alloc(s, "x"), y = g.alloc(s, "y");
  fill_random(ctx(), x, 1);
  Tensor z = g.alloc(s, "z");
  const Kernel& k = ctx().kernels().get("grid_sample_probe", 5, {mode}, 0b00110, 0b10000);
  const uint32_t n = uint32_t(x.numel());
  g.rec().dispatch("probe", k,
                   {{x, Access::Read}, {x, Access::Read, TexelFormat::R32F}, {x, Access::Read, TexelFormat::RGBA32F},
                    {y, Access::Write}, {z, Access::Write, TexelFormat::RGBA32F}},
                   n, {uint32_t((n / 16 + 63) / 64), 1, 1});
  run_timed(state, g, mode == 9u ? double(n) / 16.0 * 256.0 * 16.0 * 2.0 : 0.0, double(x.bytes() + y.bytes()));
}
BENCHMARK_CAPTURE(BM_Probe, copy_ssbo, 0u)->Name("probe/copy_ssbo_vec4")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Probe, copy_texel, 1u)->Name("probe/copy_texel_rgba32f")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Probe, gather_ssbo, 2u)->Name("probe/gather4_ssbo")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Probe, gather_texel, 3u)->Name("probe/gather4_texel_r32f")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Probe, gather_ssbo_m, 4u)->Name("probe/gather4_ssbo_masked")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Probe, gather_texel_m, 5u)->Name("probe/gather4_texel_r32f_masked")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Probe, copy_texel_image, 6u)->Name("probe/copy_texel_imagestore")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Probe, store_ssbo, 7u)->Name("probe/store_ssbo_vec4")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Probe, fma_peak, 9u)->Name("probe/fma_peak_registers")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Probe, store_image, 8u)->Name("probe/store_imagestore")->UseManualTime()->Unit(benchmark::kMillisecond);

// --- correlation -------------------------------------------------------------------------
const Shape kCorr{4, 96, 32, 104};

void BM_Correlation(benchmark::State& state, std::optional<KernelVariant> v) {
  Graph g(ctx(), forward_options());
  Tensor a = g.alloc(kCorr, "a"), b = g.alloc(kCorr, "b");
  fill_random(ctx(), a, 1);
  fill_random(ctx(), b, 2);
  Tensor y;
  {
    RecordWith rw(state, v);
    if (rw.skip()) return;
    y = ops::correlation(g, a, b, 4);
  }
  run_timed(state, g, 2.0 * double(y.numel()) * double(kCorr[1]), double(a.bytes() + b.bytes() + y.bytes()));
  report_forward(g);
}
BENCHMARK_CAPTURE(BM_Correlation, default, std::nullopt)->Name("corr_d4/4x96x32x104")->UseManualTime()->Unit(benchmark::kMillisecond);

// Forward + loss + backward for both inputs; bytes of the backward alone (dy, a, b read;
// da, db written).
void BM_CorrelationTrain(benchmark::State& state, std::optional<KernelVariant> v) {
  Graph g(ctx(), GraphOptions{true});
  Tensor a = g.alloc(kCorr, "a"), b = g.alloc(kCorr, "b");
  fill_random(ctx(), a, 1);
  fill_random(ctx(), b, 2);
  a.set_requires_grad(true);
  b.set_requires_grad(true);
  Tensor y;
  {
    RecordWith rw(state, v);
    if (rw.skip()) return;
    y = ops::correlation(g, a, b, 4);
    g.backward(seeded_loss(g, y));
  }
  run_timed(state, g, 3 * 2.0 * double(y.numel()) * double(kCorr[1]),
            double(y.bytes() + 4 * a.bytes()));
  report_backward(state, g, "correlation_bwd");
}
BENCHMARK_CAPTURE(BM_CorrelationTrain, default, std::nullopt)
    ->Name("corr_d4_fwd+bwd/4x96x32x104")->UseManualTime()->Unit(benchmark::kMillisecond);

// --- warps -------------------------------------------------------------------------------
const Shape kImage{4, 32, 128, 416};

void BM_FlowWarp(benchmark::State& state, std::optional<KernelVariant> v) {
  Graph g(ctx(), forward_options());
  Tensor im = g.alloc(kImage, "image"), flow = g.alloc(Shape{4, 2, 128, 416}, "flow");
  fill_random(ctx(), im, 1);
  fill_flow(ctx(), flow);
  Tensor y;
  {
    RecordWith rw(state, v);
    if (rw.skip()) return;
    y = ops::flow_warp(g, im, flow);
  }
  run_timed(state, g, 8.0 * double(y.numel()), double(im.bytes() + flow.bytes() + y.bytes()));
  report_forward(g);
}
BENCHMARK_CAPTURE(BM_FlowWarp, default, std::nullopt)->Name("flow_warp/4x32x128x416")->UseManualTime()->Unit(benchmark::kMillisecond);

void BM_FlowWarpTrain(benchmark::State& state, std::optional<KernelVariant> v) {
  Graph g(ctx(), GraphOptions{true});
  Tensor im = g.alloc(kImage, "image"), flow = g.alloc(Shape{4, 2, 128, 416}, "flow");
  fill_random(ctx(), im, 1);
  fill_flow(ctx(), flow);
  im.set_requires_grad(true);
  flow.set_requires_grad(true);
  Tensor y;
  {
    RecordWith rw(state, v);
    if (rw.skip()) return;
    y = ops::flow_warp(g, im, flow);
    g.backward(seeded_loss(g, y));
  }
  run_timed(state, g, 24.0 * double(y.numel()), double(3 * im.bytes() + 2 * flow.bytes() + y.bytes()));
  report_backward(state, g, "flow_warp_bwd");
}
BENCHMARK_CAPTURE(BM_FlowWarpTrain, default, std::nullopt)
    ->Name("flow_warp_fwd+bwd/4x32x128x416")->UseManualTime()->Unit(benchmark::kMillisecond);

// The same four cases under each kernel variant, one run comparing them (after the default
// cases so that the names filtered by docs/kernels.md keep their meaning).
const bool kVariantCases = [] {
  for (KernelVariant v : {KernelVariant::Lanes8, KernelVariant::Tiled, KernelVariant::Generic}) {
    const std::string tag = std::string("/") + kernel_variant_name(v);
    benchmark::RegisterBenchmark(("corr_d4/4x96x32x104" + tag).c_str(), BM_Correlation, std::optional(v))
        ->UseManualTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("corr_d4_fwd+bwd/4x96x32x104" + tag).c_str(), BM_CorrelationTrain, std::optional(v))
        ->UseManualTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("flow_warp/4x32x128x416" + tag).c_str(), BM_FlowWarp, std::optional(v))
        ->UseManualTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("flow_warp_fwd+bwd/4x32x128x416" + tag).c_str(), BM_FlowWarpTrain, std::optional(v))
        ->UseManualTime()->Unit(benchmark::kMillisecond);
  }
  return true;
}();

void BM_GridSample(benchmark::State& state) {
  // View synthesis style: a 3-channel image sampled at smooth projected coordinates, with the
  // validity mask.
  Graph g(ctx());
  const Shape s{4, 3, 128, 416};
  Tensor im = g.alloc(s, "image"), coords = g.alloc(Shape{4, 2, 128, 416}, "coords");
  fill_random(ctx(), im, 1);
  std::vector<float> v(size_t(coords.numel()));
  for (int64_t n = 0; n < 4; ++n)
    for (int64_t y = 0; y < 128; ++y)
      for (int64_t x = 0; x < 416; ++x) {
        v[size_t(((n * 2) * 128 + y) * 416 + x)] = float(x) * 0.97f + 3.3f + 0.01f * float(y);
        v[size_t(((n * 2 + 1) * 128 + y) * 416 + x)] = float(y) * 1.02f - 1.7f;
      }
  coords.upload(ctx(), v);
  Tensor valid;
  Tensor y = ops::grid_sample(g, im, coords, &valid);
  run_timed(state, g, 8.0 * double(y.numel()), double(im.bytes() + coords.bytes() + y.bytes() + valid.bytes()));
}
BENCHMARK(BM_GridSample)->Name("grid_sample+valid/4x3x128x416")->UseManualTime()->Unit(benchmark::kMillisecond);

// --- resize ------------------------------------------------------------------------------
void BM_Resize(benchmark::State& state, bool bilinear, Shape in, int64_t H2, int64_t W2, bool train) {
  Graph g(ctx(), GraphOptions{train});
  Tensor x = g.alloc(in, "x");
  fill_random(ctx(), x, 1);
  x.set_requires_grad(train);
  Tensor y = bilinear ? ops::resize_bilinear(g, x, H2, W2) : ops::resize_nearest(g, x, H2, W2);
  if (train) g.backward(seeded_loss(g, y));
  run_timed(state, g, (bilinear ? 12.0 : 0.0) * double(y.numel()), double(x.bytes() + y.bytes()) * (train ? 3 : 1));
  if (train) report_backward(state, g, bilinear ? "resize_bilinear_bwd" : "resize_nearest_bwd");
}
BENCHMARK_CAPTURE(BM_Resize, up, true, Shape{4, 32, 64, 208}, 128, 416, false)
    ->Name("resize_bilinear/4x32x64x208->128x416")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Resize, down, true, Shape{4, 32, 128, 416}, 64, 208, false)
    ->Name("resize_bilinear/4x32x128x416->64x208")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Resize, up_train, true, Shape{4, 32, 64, 208}, 128, 416, true)
    ->Name("resize_bilinear_fwd+bwd/4x32x64x208->128x416")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Resize, nearest, false, Shape{4, 32, 64, 208}, 128, 416, false)
    ->Name("resize_nearest/4x32x64x208->128x416")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Resize, nearest_train, false, Shape{4, 32, 64, 208}, 128, 416, true)
    ->Name("resize_nearest_fwd+bwd/4x32x64x208->128x416")->UseManualTime()->Unit(benchmark::kMillisecond);

// --- avg_pool ----------------------------------------------------------------------------
void BM_Pool(benchmark::State& state, Shape in, int k, int s, int p, bool train) {
  Graph g(ctx(), GraphOptions{train});
  Tensor x = g.alloc(in, "x");
  fill_random(ctx(), x, 1);
  x.set_requires_grad(train);
  Tensor y = ops::avg_pool2d(g, x, k, s, p);
  if (train) g.backward(seeded_loss(g, y));
  run_timed(state, g, double(k * k) * double(y.numel()), double(x.bytes() + y.bytes()) * (train ? 3 : 1));
  if (train) report_backward(state, g, "avg_pool2d_bwd");
}
BENCHMARK_CAPTURE(BM_Pool, ssim, Shape{4, 3, 128, 416}, 3, 1, 1, false)
    ->Name("avg_pool_3x3s1/4x3x128x416")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Pool, ssim_train, Shape{4, 3, 128, 416}, 3, 1, 1, true)
    ->Name("avg_pool_3x3s1_fwd+bwd/4x3x128x416")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Pool, down, Shape{4, 32, 128, 416}, 2, 2, 0, false)
    ->Name("avg_pool_2x2s2/4x32x128x416")->UseManualTime()->Unit(benchmark::kMillisecond);

// --- batch_norm2d (training, fused relu: DepthNet's and MotionNet's blocks) ---------------
// GB/s counts the forward's two reads and one write (x: stats, apply; y), and the backward's
// x, dy and y read twice (reduce, input gradient) plus the dx write.
void BM_BatchNorm(benchmark::State& state, Shape in, bool train) {
  Graph g(ctx(), GraphOptions{train});
  Tensor x = g.alloc(in, "x");
  fill_random(ctx(), x, 1);
  x.set_requires_grad(train);
  const int64_t C = in[1];
  ops::BatchNorm2d bn{g.alloc(Shape{C}, "gamma"), g.alloc(Shape{C}, "beta"), g.alloc(Shape{C}, "rm"),
                      g.alloc(Shape{C}, "rv")};
  ops::fill(g, bn.gamma, 1.0f);
  ops::fill(g, bn.beta, 0.1f);
  ops::fill(g, bn.running_mean, 0.0f);
  ops::fill(g, bn.running_var, 1.0f);
  Tensor y = ops::batch_norm2d(g, x, bn, true, true);
  if (train) g.backward(seeded_loss(g, y));
  run_timed(state, g, 5.0 * double(x.numel()), double(x.bytes()) * (train ? 10 : 3));
  if (train) report_backward(state, g, "batch_norm2d_bwd");
}
BENCHMARK_CAPTURE(BM_BatchNorm, fwd, Shape{4, 32, 128, 416}, false)
    ->Name("batch_norm_relu/4x32x128x416")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BatchNorm, train, Shape{4, 32, 128, 416}, true)
    ->Name("batch_norm_relu_fwd+bwd/4x32x128x416")->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace epc::bench
