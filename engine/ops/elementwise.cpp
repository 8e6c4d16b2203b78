#include "engine/ops/elementwise.hpp"

#include <bit>
#include <cstddef>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/tensor_io.hpp"

namespace epc::ops {
namespace {

using detail::grid;
using detail::u32;

struct UnarySpec {  // shaders/unary.comp
  Unary op = Unary::Relu;  // OP: codes of shaders/common/unary_ops.glsl
  std::vector<uint32_t> constants() const { return spec_words(op); }
};
struct UnaryBwdSpec {  // shaders/unary_bwd.comp
  Unary op = Unary::Relu;
  std::vector<uint32_t> constants() const { return spec_words(op); }
};
struct BinarySpec {  // shaders/binary.comp
  Binary op = Binary::Add;  // OP: codes of shaders/common/binary_ops.glsl
  bool broadcast = false;   // BROADCAST: an input is broadcast (strides in the push constants)
  bool row_chunks = false;  // ROW_CHUNKS: rows are whole chunks (a multiple of EW_CHUNK long)
  std::vector<uint32_t> constants() const { return spec_words(op, broadcast, row_chunks); }
};
struct BinaryBwdSpec {  // shaders/binary_bwd.comp
  Binary op = Binary::Add;
  uint32_t wrt = 0;  // WRT: 0 the first input, 1 the second
  bool broadcast = false;
  bool row_chunks = false;  // ROW_CHUNKS: the target has whole rows, summed by chunks of rows
  std::vector<uint32_t> constants() const { return spec_words(op, wrt, broadcast, row_chunks); }
};

struct UnaryPush { uint32_t n; float a, b; };  // P of unary.comp
static_assert(sizeof(UnaryPush) == 12);
struct UnaryBwdPush { uint32_t n; float a, b; uint32_t accumulate; };  // P of unary_bwd.comp
static_assert(sizeof(UnaryBwdPush) == 16);
// P of binary.comp: std430 puts the uvec4s at 16-byte offsets, after the padding.
struct BinaryPush { uint32_t n, pad[3]; uint32_t dims[4], sa[4], sb[4]; };
static_assert(sizeof(BinaryPush) == 64 && offsetof(BinaryPush, dims) == 16 && offsetof(BinaryPush, sb) == 48);
struct BinaryBwdPush {  // P of binary_bwd.comp
  uint32_t n, accumulate, reduce_count, chunk;
  uint32_t dims[4], tdims[4], sa[4], sb[4];
};
static_assert(sizeof(BinaryBwdPush) == 80 && offsetof(BinaryBwdPush, dims) == 16 && offsetof(BinaryBwdPush, sb) == 64);

const char* unary_name(Unary op) {
  static const char* names[] = {"relu", "leaky_relu", "sigmoid", "exp",   "log",  "abs",
                                "sqrt", "square",     "affine",  "clamp", "tanh", "reciprocal"};
  return names[uint32_t(op)];
}
const char* binary_name(Binary op) {
  static const char* names[] = {"add", "sub", "mul", "div", "maximum", "minimum"};
  return names[uint32_t(op)];
}

// Row-major strides of `s` padded to 4-D, with 0 where s is broadcast to `out`.
void broadcast_strides(const Shape& s, const Shape& out, uint32_t* strides) {
  auto d = s.padded4(), o = out.padded4();
  uint32_t stride = 1;
  for (int i = 3; i >= 0; --i) {
    strides[i] = (d[i] == 1 && o[i] != 1) ? 0 : stride;
    stride *= uint32_t(d[i]);
  }
}

void dims4(const Shape& s, uint32_t* out) {
  auto d = s.padded4();
  for (int i = 0; i < 4; ++i) out[i] = uint32_t(d[i]);
}

}  // namespace

Shape broadcast_shape(const Shape& a, const Shape& b, const char* op) {
  auto mismatch = [&] {
    return Error(std::string(op) + ": shapes " + a.str() + " and " + b.str() +
                 " do not broadcast (equal rank; each dim equal or 1)");
  };
  if (a.rank() != b.rank()) throw mismatch();
  std::vector<int64_t> d(a.rank());
  for (size_t i = 0; i < a.rank(); ++i) {
    if (a[i] != b[i] && a[i] != 1 && b[i] != 1) throw mismatch();
    d[i] = a[i] == 1 ? b[i] : a[i];
  }
  return Shape(d);
}

void fill(Graph& g, const Tensor& t, float value) {
  Graph::OpScope scope(g, "fill");
  detail::require_defined("fill", "tensor", t);
  // A transfer command, not a dispatch: on lavapipe it wakes no worker thread (docs/engine.md).
  g.rec().fill("fill", t, std::bit_cast<uint32_t>(value));
}

Tensor unary(Graph& g, Unary op, const Tensor& x, float a, float b) {
  const char* name = unary_name(op);
  Graph::OpScope scope(g, name);
  detail::require_defined(name, "input", x);
  if (op == Unary::Clamp && !(a <= b))
    throw Error(std::string("clamp: lower bound ") + std::to_string(a) + " above upper bound " + std::to_string(b));
  const uint32_t n = u32(x.numel(), name);
  const bool texel = detail::texel_inputs(g.ctx(), {x});
  const Kernel& fwd = detail::io_kernel(g.ctx(), "unary", 2, texel, {0}, UnarySpec{.op = op});
  Tensor y = g.alloc(x.shape(), std::string(name) + "(" + x.name() + ")");
  const UnaryPush push{n, a, b};
  g.rec().dispatch(name, fwd, {detail::io_input(x, texel), {y, Access::Write}}, push, detail::ew_grid(n),
                   {double(n), 2.0 * double(x.bytes())});
  if (g.needs_grad({x})) {
    g.record_backward(name, {y}, [=](Graph& gg) {
      GradTarget dx = gg.grad_target(x);
      detail::record_unary_bwd(gg, std::string(name) + "_bwd", op, a, b, x, y, gg.grad(y), dx.grad, dx.accumulate,
                               {2.0 * n, (4.0 + dx.accumulate) * double(x.bytes())});
    });
  }
  return y;
}

Tensor binary(Graph& g, Binary op, const Tensor& a, const Tensor& b) {
  const char* name = binary_name(op);
  Graph::OpScope scope(g, name);
  detail::require_defined(name, "first input", a);
  detail::require_defined(name, "second input", b);
  const Shape out = broadcast_shape(a.shape(), b.shape(), name);
  const bool broadcast = a.shape() != out || b.shape() != out;
  const uint32_t n = u32(out.numel(), name);
  BinaryPush push{n, {}, {}, {}, {}};
  dims4(out, push.dims);
  broadcast_strides(a.shape(), out, push.sa);
  broadcast_strides(b.shape(), out, push.sb);
  // Rows a multiple of the chunk long: each chunk lies in one row of a and of b.
  const bool row_chunks = broadcast && push.dims[3] % detail::kChunk == 0;
  const bool texel = detail::texel_inputs(g.ctx(), {a, b});
  const Kernel& fwd = detail::io_kernel(g.ctx(), "binary", 3, texel, {0, 1},
                                        BinarySpec{.op = op, .broadcast = broadcast, .row_chunks = row_chunks});
  Tensor y = g.alloc(out, std::string(name) + "(" + a.name() + ", " + b.name() + ")");
  g.rec().dispatch(name, fwd, {detail::io_input(a, texel), detail::io_input(b, texel), {y, Access::Write}}, push,
                   detail::ew_grid(n),
                   {double(n), double(a.bytes() + b.bytes() + y.bytes())});
  if (g.needs_grad({a, b})) {
    g.record_backward(name, {y}, [=](Graph& gg) {
      for (uint32_t wrt = 0; wrt < 2; ++wrt) {
        const Tensor& target = wrt == 0 ? a : b;
        if (!target.requires_grad()) continue;
        GradTarget dx = gg.grad_target(target);
        BinaryBwdPush bp{};
        bp.n = uint32_t(target.numel());
        bp.accumulate = dx.accumulate;
        bp.reduce_count = uint32_t(out.numel() / target.numel());
        bp.chunk = bp.reduce_count;
        std::copy(push.dims, push.dims + 4, bp.dims);
        dims4(target.shape(), bp.tdims);
        std::copy(push.sa, push.sa + 4, bp.sa);
        std::copy(push.sb, push.sb + 4, bp.sb);
        // Broadcast sums past the loop budget in chunks of kSerialTerms (whole rows where the
        // shader reads rows 4 at a time), one invocation each, whose partials sum_splits adds
        // in order; targets with whole rows otherwise sum chunks of rows (the same terms in the
        // same order).
        const bool chunked = broadcast && bp.reduce_count > detail::kSerialTerms;
        if (chunked) {
          const bool rows4 = bp.tdims[3] == 1 && bp.dims[3] % 4 == 0;  // the shader's row path
          bp.chunk = rows4 ? std::max<uint32_t>(1, detail::kSerialTerms / bp.dims[3]) * bp.dims[3] : detail::kSerialTerms;
        }
        const uint32_t chunks = detail::div_up(bp.reduce_count, bp.chunk);
        const bool target_rows = row_chunks && !chunked && bp.tdims[3] == bp.dims[3];
        const Tensor dy = gg.grad(y);
        const bool tb = detail::texel_inputs(gg.ctx(), {a, b, dy});
        const BinaryBwdSpec spec{.op = op, .wrt = wrt, .broadcast = broadcast, .row_chunks = target_rows};
        const Kernel& bwd = detail::io_kernel(gg.ctx(), "binary_bwd", 4, tb, {0, 1, 2}, spec);
        std::string row = std::string(name) + "_bwd";  // the profile's row
        if (detail::profile_shapes()) row.append(" ").append(target.shape().str()).append(" of ").append(out.str());
        const Tensor sums = chunked ? gg.alloc(Shape{int64_t(chunks) * target.numel()}, dx.grad.name() + ".partial") : dx.grad;
        if (chunked) bp.accumulate = 0;
        gg.rec().dispatch(row, bwd,
                          {detail::io_input(a, tb), detail::io_input(b, tb), detail::io_input(dy, tb),
                           {sums, bp.accumulate ? Access::ReadWrite : Access::Write}},
                          bp,
                          broadcast && !target_rows ? grid(int64_t(bp.n) * chunks) : detail::ew_grid(bp.n),
                          {2.0 * n, 4.0 * double(y.bytes())});
        if (chunked) detail::sum_splits(gg, row, sums, chunks, dx.grad, dx.accumulate);
      }
    });
  }
  return y;
}

namespace detail {

void copy_or_add(Graph& g, const char* op, const Tensor& src, const Tensor& dst, bool accumulate) {
  if (src.numel() != dst.numel())
    throw Error(std::string(op) + ": cannot copy " + src.shape().str() + " into " + dst.shape().str());
  // unary_bwd with the identity's derivative: dst (=, +=) src * 1.
  const uint32_t n = u32(src.numel(), op);
  record_unary_bwd(g, op, Unary::Affine, 1.0f, 0.0f, src, src, src, dst, accumulate,
                   {accumulate ? double(n) : 0.0, (2.0 + accumulate) * double(src.bytes())});
}

const Kernel& unary_bwd_kernel(Context& ctx, Unary op, bool texel) {
  return io_kernel(ctx, "unary_bwd", 4, texel, {0, 1, 2}, UnaryBwdSpec{.op = op});
}

void record_unary_bwd(Graph& g, const std::string& name, Unary op, float a, float b, const Tensor& x, const Tensor& y,
                      const Tensor& dy, const Tensor& dx, bool accumulate, OpCost cost) {
  const uint32_t n = u32(dx.numel(), name.c_str());
  const UnaryBwdPush push{n, a, b, accumulate};
  const bool texel = texel_inputs(g.ctx(), {x, y, dy});
  g.rec().dispatch(name, unary_bwd_kernel(g.ctx(), op, texel),
                   {io_input(x, texel), io_input(y, texel), io_input(dy, texel),
                    {dx, accumulate ? Access::ReadWrite : Access::Write}},
                   push, ew_grid(n), cost);
}

}  // namespace detail

Tensor reshape(Graph& g, const Tensor& x, const Shape& shape) {
  Graph::OpScope scope(g, "reshape");
  detail::require_defined("reshape", "input", x);
  if (shape.numel() != x.numel())
    throw Error("reshape: cannot view '" + x.name() + "' " + x.shape().str() + " as " + shape.str());
  detail::unary_bwd_kernel(g.ctx(), Unary::Affine);  // fetched before anything is recorded
  Tensor y = Tensor::view(x, 0, shape, "reshape(" + x.name() + ")");
  if (g.needs_grad({x})) {
    g.record_backward("reshape", {y}, [=](Graph& gg) {
      GradTarget dx = gg.grad_target(x);
      detail::copy_or_add(gg, "reshape_bwd", gg.grad(y), dx.grad, dx.accumulate);
    });
  }
  return y;
}

Tensor stop_gradient(Graph& g, const Tensor& x) {
  Graph::OpScope scope(g, "stop_gradient");
  detail::require_defined("stop_gradient", "input", x);
  return Tensor::view(x, 0, x.shape(), "stop_gradient(" + x.name() + ")");  // a view never requires grad
}

}  // namespace epc::ops
