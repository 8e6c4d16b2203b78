#pragma once
// Runs one op on the device with autograd, and checks gradients against central finite
// differences of a double-precision CPU reference.
#include <cstdint>
#include <functional>
#include <random>
#include <optional>
#include <string>
#include <vector>

#include "engine/graph.hpp"

namespace epc::test {

struct HostTensor {
  Shape shape;
  std::vector<float> data;
};

HostTensor random_tensor(const Shape& shape, uint32_t seed, float lo = -1.f, float hi = 1.f);

using DeviceOp = std::function<Tensor(Graph&, const std::vector<Tensor>&)>;
using ReferenceOp = std::function<std::vector<double>(const std::vector<std::vector<double>>&)>;

struct OpResult {
  Shape shape;
  std::vector<float> output;
  std::vector<std::vector<float>> grads;  // per input; empty where not requested
};

// One op recorded once (forward, then backward of loss = sum(dy * op(inputs)) when dy is
// given) and replayable. wants_grad[i] marks the inputs whose gradient is computed.
class OpGraph {
 public:
  OpGraph(const std::vector<HostTensor>& inputs, const DeviceOp& op, const std::vector<float>* dy = nullptr,
          std::vector<bool> wants_grad = {});
  OpResult run();
  Graph& graph() { return g_; }

 private:
  Graph g_;
  std::vector<Tensor> in_, grads_;
  Tensor y_;
};

inline OpResult run_op(const std::vector<HostTensor>& inputs, const DeviceOp& op,
                       const std::vector<float>* dy = nullptr, std::vector<bool> wants_grad = {}) {
  return OpGraph(inputs, op, dy, std::move(wants_grad)).run();
}

// Runs the recorded op twice and expects the same bits in the output and every gradient.
void expect_bitwise_replay(const std::vector<HostTensor>& inputs, const DeviceOp& op, const std::vector<float>* dy,
                           const std::string& what);

// The op's output and every gradient under the texel-buffer kernels of ops/tensor_io.hpp (the
// lanes8 default) and under their storage-buffer twins (EPC_TENSOR_IO_SSBO=1) have the same bits.
// `texel_kernel` must be recorded by no run with the switch set, and by the default run exactly
// when `expect_texel` (the inputs fit RGBA32F views; unset: not checked, for the binary kernels,
// which the harness's own loss records too).
void expect_texel_inputs_agree(const std::vector<HostTensor>& inputs, const DeviceOp& op, const std::vector<float>* dy,
                               const std::string& texel_kernel, std::optional<bool> expect_texel,
                               const std::string& what);

std::vector<double> to_double(const std::vector<float>& v);

// d/d(inputs[which]) of sum(dy * ref(inputs)) by central differences with step h.
std::vector<double> finite_difference(const ReferenceOp& ref, const std::vector<HostTensor>& inputs, size_t which,
                                      const std::vector<float>& dy, double h = 1e-5);

// For a scalar-valued op: the gradient of each input marked in `check` against central
// differences of the device op itself along the gradient and a random direction (step h[i]
// for input i), in
// float: for composed functions (a training loss) with no double reference. Passes where
// |<grad, v> - (f(x + h v) - f(x - h v)) / 2h| <= atol + rtol * |that difference| + the float
// rounding of f over 2h (32 units in the last place of f(x)). Kinks (|.|, max, clamps, the
// bilinear cells) that the step crosses blur the difference: hence a relative tolerance.
void expect_directional_gradients(const std::vector<HostTensor>& inputs, const DeviceOp& op,
                                  const std::vector<bool>& check, const std::vector<double>& h, double rtol,
                                  double atol, const std::string& what);

// Expects f to throw an Error whose message contains every one of `parts`.
void expect_error(const std::function<void()>& f, const std::vector<std::string>& parts);

// Element-wise |a - b| <= atol + rtol * |b|, reporting the worst element.
void expect_close(const std::vector<float>& actual, const std::vector<double>& expected, double atol, double rtol,
                  const std::string& what);

}  // namespace epc::test
