#include <cstdio>

#include "apps/bench/bench_common.hpp"
#include "engine/ops/conv2d.hpp"

namespace epc::bench {

void print_variant_table(Context& c) {
  using ops::detail::Conv2dPass;
  struct Layer {
    const char* label;
    Shape x, w;
    ops::Conv2dParams p;
  };
  const Layer layers[] = {
      {"3x3 64->64 4x64x128x416", Shape{4, 64, 128, 416}, Shape{64, 64, 3, 3}, ops::Conv2dParams::square(1, 1)},
      {"7x7s2 3->32 4x3x256x832", Shape{4, 3, 256, 832}, Shape{32, 3, 7, 7}, ops::Conv2dParams::square(2, 3)},
      {"3x3 529->128 4x529x32x104", Shape{4, 529, 32, 104}, Shape{128, 529, 3, 3}, ops::Conv2dParams::square(1, 1)},
  };
  std::printf("  conv2d kernels (fwd | bwd_data | bwd_weight):\n");
  for (const Layer& l : layers)
    std::printf("    %-28s %s | %s | %s\n", l.label,
                ops::detail::conv2d_variant(c, Conv2dPass::Forward, l.x, l.w, l.p).c_str(),
                ops::detail::conv2d_variant(c, Conv2dPass::BackwardData, l.x, l.w, l.p).c_str(),
                ops::detail::conv2d_variant(c, Conv2dPass::BackwardWeight, l.x, l.w, l.p).c_str());
}

}  // namespace epc::bench
