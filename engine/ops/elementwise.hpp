#pragma once
// Element-wise ops with their gradients. Binary ops broadcast numpy-style over dims of size
// 1 between tensors of equal rank ({N,1,H,W} * {N,3,H,W}, {1,C,1,1} + {N,C,H,W}).
#include "engine/graph.hpp"

namespace epc::ops {

enum class Unary : uint32_t {  // codes of shaders/common/unary_ops.glsl
  Relu = 0, LeakyRelu = 1, Sigmoid = 2, Exp = 3, Log = 4, Abs = 5, Sqrt = 6, Square = 7,
  Affine = 8, Clamp = 9, Tanh = 10, Reciprocal = 11,
};
enum class Binary : uint32_t { Add = 0, Sub = 1, Mul = 2, Div = 3, Max = 4, Min = 5 };

Tensor unary(Graph& g, Unary op, const Tensor& x, float a = 0.f, float b = 0.f);
Tensor binary(Graph& g, Binary op, const Tensor& a, const Tensor& b);

inline Tensor relu(Graph& g, const Tensor& x) { return unary(g, Unary::Relu, x); }
inline Tensor leaky_relu(Graph& g, const Tensor& x, float slope = 0.1f) { return unary(g, Unary::LeakyRelu, x, slope); }
inline Tensor sigmoid(Graph& g, const Tensor& x) { return unary(g, Unary::Sigmoid, x); }
inline Tensor exp(Graph& g, const Tensor& x) { return unary(g, Unary::Exp, x); }
inline Tensor log(Graph& g, const Tensor& x) { return unary(g, Unary::Log, x); }
inline Tensor abs(Graph& g, const Tensor& x) { return unary(g, Unary::Abs, x); }
inline Tensor sqrt(Graph& g, const Tensor& x) { return unary(g, Unary::Sqrt, x); }
inline Tensor square(Graph& g, const Tensor& x) { return unary(g, Unary::Square, x); }
inline Tensor tanh(Graph& g, const Tensor& x) { return unary(g, Unary::Tanh, x); }
inline Tensor reciprocal(Graph& g, const Tensor& x) { return unary(g, Unary::Reciprocal, x); }
// y = a * x + b
inline Tensor affine(Graph& g, const Tensor& x, float a, float b) { return unary(g, Unary::Affine, x, a, b); }
inline Tensor scale(Graph& g, const Tensor& x, float a) { return unary(g, Unary::Affine, x, a, 0.f); }
inline Tensor clamp(Graph& g, const Tensor& x, float lo, float hi) { return unary(g, Unary::Clamp, x, lo, hi); }

inline Tensor add(Graph& g, const Tensor& a, const Tensor& b) { return binary(g, Binary::Add, a, b); }
inline Tensor sub(Graph& g, const Tensor& a, const Tensor& b) { return binary(g, Binary::Sub, a, b); }
inline Tensor mul(Graph& g, const Tensor& a, const Tensor& b) { return binary(g, Binary::Mul, a, b); }
inline Tensor div(Graph& g, const Tensor& a, const Tensor& b) { return binary(g, Binary::Div, a, b); }
inline Tensor maximum(Graph& g, const Tensor& a, const Tensor& b) { return binary(g, Binary::Max, a, b); }
inline Tensor minimum(Graph& g, const Tensor& a, const Tensor& b) { return binary(g, Binary::Min, a, b); }

// t = value everywhere (no gradient; used for gradient seeds and zeroing).
void fill(Graph& g, const Tensor& t, float value);

// The result shape of broadcasting a with b, or an Error naming op and both shapes.
Shape broadcast_shape(const Shape& a, const Shape& b, const char* op);

// x itself as a constant: the same storage, no gradient flows back to x (tf.stop_gradient).
Tensor stop_gradient(Graph& g, const Tensor& x);

// A tensor of another shape with the same elements (no copy: a view of x's storage);
// the gradient is copied back.
Tensor reshape(Graph& g, const Tensor& x, const Shape& shape);

namespace detail {
// dst = src, or dst += src (equal element counts; shapes may differ). No autograd.
void copy_or_add(Graph& g, const char* op, const Tensor& src, const Tensor& dst, bool accumulate);

// The backward of unary(op, x, a, b) (shaders/unary_bwd.comp): dx (=, +=) dy * op'(x, y) with
// y = unary(op, x, a, b), for ops that record it themselves. Fetch the kernel before anything
// is recorded (an op checks and fetches first), then record.
const Kernel& unary_bwd_kernel(Context& ctx, Unary op, bool texel = false);
void record_unary_bwd(Graph& g, const std::string& name, Unary op, float a, float b, const Tensor& x, const Tensor& y,
                      const Tensor& dy, const Tensor& dx, bool accumulate, OpCost cost);
}  // namespace detail

}  // namespace epc::ops
