// Whole networks: forward and forward + backward time, and peak device memory, at the small
// CPU configuration (width 0.25, 384x128, batch 4) and the paper's (full width, 832x256,
// batch 4). `epc-bench --describe depth|motion|flow` prints the layers.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>

#include "apps/bench/bench_common.hpp"
#include "apps/bench/describe.hpp"
#include "engine/memory.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "nets/depth_net.hpp"
#include "nets/flow_net.hpp"
#include "nets/init.hpp"
#include "nets/motion_net.hpp"

namespace epc::bench {
namespace {

enum class Net { Depth, Motion, Flow };

struct Size {
  double width;
  int64_t h, w, batch;
};
const Size kSmall{0.25, 128, 384, 4}, kPaper{1.0, 256, 832, 4};

// Builds net `which` and records its forward (and the backward of the mean of its finest
// output when `backward`) into g; returns the scalar.
Tensor record(Graph& g, ParameterSet& ps, Net which, const Size& s, bool backward, nets::Trace* trace = nullptr) {
  const Shape img{s.batch, 3, s.h, s.w};
  Tensor out;
  if (which == Net::Depth) {
    std::unique_ptr<nets::DepthNet> keep;  // the recording holds the tensors it needs
    keep = std::make_unique<nets::DepthNet>(ps, nets::DepthNetConfig{s.width, s.h, s.w});
    ps.materialize();
    nets::init_parameters(ps, 1);
    g.use_parameters(ps);
    Tensor x = g.input(img, "image");
    fill_input(g, x, 1);
    out = keep->forward(g, x, nets::Mode::Train, trace).depth[0];
  } else if (which == Net::Motion) {
    std::unique_ptr<nets::MotionNet> keep;  // the recording holds the tensors it needs
    keep = std::make_unique<nets::MotionNet>(ps, nets::MotionNetConfig{s.width, s.h, s.w, 2});
    ps.materialize();
    nets::init_parameters(ps, 1);
    g.use_parameters(ps);
    Tensor t = g.input(img, "target"), a = g.input(img, "prev"), b = g.input(img, "next");
    for (const Tensor& x : {t, a, b}) fill_input(g, x, 2);
    out = keep->forward(g, t, {a, b}, nets::Mode::Train, trace).mask[0];
  } else {
    std::unique_ptr<nets::FlowNet> keep;  // the recording holds the tensors it needs
    keep = std::make_unique<nets::FlowNet>(ps, nets::FlowNetConfig{s.width, s.h, s.w});
    ps.materialize();
    nets::init_parameters(ps, 1);
    g.use_parameters(ps);
    Tensor a = g.input(img, "image1"), b = g.input(img, "image2");
    for (const Tensor& x : {a, b}) fill_input(g, x, 3);
    out = keep->forward(g, a, b, trace).full;
  }
  Tensor loss = ops::mean(g, out);
  if (backward) g.backward(loss);
  return loss;
}

void BM_Net(benchmark::State& state, Net which, Size size, bool backward) {
  Context& c = ctx();
  c.allocator().reset_peak();
  const auto before = c.allocator().stats().in_use;
  ParameterSet ps(c);
  // EPC_NET_PROFILE set: every dispatch is timed and the per-op table of the last replay printed.
  const bool profile = std::getenv("EPC_NET_PROFILE") != nullptr;
  Graph g(c, GraphOptions{profile});
  record(g, ps, which, size, backward);
  run_graph(state, g, 0, 0);
  if (profile) std::fprintf(stderr, "%s", Recorder::format_profile(g.profile()).c_str());
  state.counters["peak_MiB"] = double(c.allocator().stats().peak_in_use - before) / double(1 << 20);
  state.counters["params_M"] = double(ps.count()) * 1e-6;
  state.counters["barriers"] = double(g.rec().barrier_count());  // memory reuse adds write-after-read ones
  // The shared tensors' arenas and the least any placement of them could take.
  state.counters["arena_MiB"] = double(g.memory().arena_bytes) / double(1 << 20);
  state.counters["live_MiB"] = double(g.memory().peak_live_bytes) / double(1 << 20);
}

void register_nets() {
  struct Named { const char* name; Net net; };
  for (Named n : {Named{"depth", Net::Depth}, Named{"motion", Net::Motion}, Named{"flow", Net::Flow}})
    for (auto [label, size] : {std::pair<const char*, Size>{"small_384x128_b4", kSmall}, {"paper_832x256_b4", kPaper}})
      for (bool bwd : {false, true}) {
        std::string name = std::string("net/") + n.name + (bwd ? "_fwd_bwd/" : "_fwd/") + label;
        auto* b = benchmark::RegisterBenchmark(name.c_str(), BM_Net, n.net, size, bwd);
        // As many replays as fit 0.5 s: one on a CPU device, many on a GPU.
        b->UseManualTime()->Unit(benchmark::kMillisecond)->MinTime(0.5)->Repetitions(size.width < 1 ? 3 : 1);
      }
}
const bool registered = (register_nets(), true);

}  // namespace

int describe(const std::string& net) {
  Net which;
  if (net == "depth") which = Net::Depth;
  else if (net == "motion") which = Net::Motion;
  else if (net == "flow") which = Net::Flow;
  else {
    std::fprintf(stderr, "epc-bench: --describe takes depth, motion or flow, not '%s'\n", net.c_str());
    return 2;
  }
  Context& c = ctx();
  ParameterSet ps(c);
  Graph g(c);
  nets::Trace trace;
  record(g, ps, which, {1.0, 256, 832, 1}, false, &trace);
  std::printf("%s network at 832x256, batch 1, full width:\n%-40s %-22s %12s\n", net.c_str(), "layer", "output",
              "parameters");
  for (const auto& l : trace) std::printf("%-40s %-22s %12lld\n", l.name.c_str(), l.output.str().c_str(), (long long)l.params);
  std::printf("%-40s %-22s %12lld\n", "total", "", (long long)ps.count());
  return 0;
}

}  // namespace epc::bench
