#include "engine/ops/pool.hpp"

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"

namespace epc::ops {
namespace {

using detail::div_up;
using detail::u32;

struct PoolPush {  // PoolPush of shaders/common/pool.glsl
  uint32_t planes, H, W, OH, OW;
  int32_t k, s, p;
  uint32_t accumulate, runs;
};
static_assert(sizeof(PoolPush) == 40);

struct AvgPoolSpec {  // shaders/avg_pool.comp
  bool vec4 = false;  // VEC4: OW % 4 == 0
  std::vector<uint32_t> constants() const { return spec_words(vec4); }
};

}  // namespace

Tensor avg_pool2d(Graph& g, const Tensor& x, int kernel, int stride, int padding) {
  const char* op = "avg_pool2d";
  Graph::OpScope scope(g, op);
  detail::require_defined(op, "input", x);
  const Shape& s = x.shape();
  const std::string desc = "input " + s.str() + ", kernel " + std::to_string(kernel) + ", stride " +
                           std::to_string(stride) + ", padding " + std::to_string(padding);
  if (s.rank() != 4) throw Error(std::string(op) + ": input must be [N,C,H,W]; got " + desc);
  if (kernel < 1 || stride < 1 || padding < 0 || padding > kernel / 2)
    throw Error(std::string(op) + ": need kernel >= 1, stride >= 1 and 0 <= padding <= kernel / 2; got " + desc);
  if (kernel > s[2] + 2 * padding || kernel > s[3] + 2 * padding)
    throw Error(std::string(op) + ": kernel larger than the padded input (" + desc + ")");
  // Loop iterations of one invocation: the forward's window rows and columns, the backward's
  // outputs over 4 inputs (op_common.hpp, kMaxLoopIterations).
  const int64_t per_input = (kernel + stride - 1) / stride, budget = detail::kMaxLoopIterations;
  if (int64_t(kernel) * (1 + kernel + 3 * stride) > budget || 4 * per_input * (1 + per_input) > budget)
    throw Error(std::string(op) + ": kernel " + std::to_string(kernel) + " with stride " + std::to_string(stride) +
                " is more than one invocation may loop over on every device (" + desc + ")");
  const int64_t OH = (s[2] + 2 * padding - kernel) / stride + 1;
  const int64_t OW = (s[3] + 2 * padding - kernel) / stride + 1;
  const Shape out{s[0], s[1], OH, OW};
  u32(out.numel(), op);
  u32(x.numel(), op);
  PoolPush push{};
  push.planes = u32(s[0] * s[1], op);
  push.H = u32(s[2], op);
  push.W = u32(s[3], op);
  push.OH = u32(OH, op);
  push.OW = u32(OW, op);
  push.k = kernel;
  push.s = stride;
  push.p = padding;
  push.runs = div_up(OW, 4);
  const Kernel& fwd = g.ctx().kernels().get("avg_pool", 2, AvgPoolSpec{.vec4 = OW % 4 == 0});
  Tensor y = g.alloc(out, std::string(op) + "(" + x.name() + ")");
  const double window = double(kernel) * double(kernel);
  g.rec().dispatch(op, fwd, {{x, Access::Read}, {y, Access::Write}}, push,
                   detail::grid(int64_t(push.runs) * push.planes * push.OH),
                   {window * double(out.numel()), double(x.bytes() + y.bytes())});
  if (g.needs_grad({x})) {
    g.record_backward(op, {y}, [=](Graph& gg) {
      GradTarget dx = gg.grad_target(x);
      PoolPush bp = push;
      bp.accumulate = dx.accumulate;
      bp.runs = div_up(push.W, 4);
      const Kernel& k = gg.ctx().kernels().get("avg_pool_bwd", 2);
      gg.rec().dispatch(std::string(op) + "_bwd", k,
                        {{gg.grad(y), Access::Read}, {dx.grad, dx.accumulate ? Access::ReadWrite : Access::Write}}, bp,
                        detail::grid(int64_t(bp.runs) * bp.planes * bp.H),
                        {window * double(out.numel()), double(y.bytes() + (1 + dx.accumulate) * x.bytes())});
    });
  }
  return y;
}

}  // namespace epc::ops
