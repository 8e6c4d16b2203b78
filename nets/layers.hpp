#pragma once
// Building blocks of the three networks: named parameters, conv / transposed-conv blocks with
// batch norm and activation, and a trace of the layers for `epc-bench --describe`.
#include <optional>
#include <string>
#include <vector>

#include "engine/graph.hpp"
#include "engine/ops/batch_norm.hpp"
#include "engine/ops/conv2d.hpp"
#include "engine/ops/conv_transpose2d.hpp"
#include "engine/parameters.hpp"

namespace epc::nets {

// A dotted name prefix in a ParameterSet: Scope(ps, "depth") / "enc1" names "depth.enc1.*".
class Scope {
 public:
  Scope(ParameterSet& ps, std::string prefix) : ps_(&ps), prefix_(std::move(prefix)) {}
  Scope operator/(const std::string& name) const { return Scope(*ps_, prefix_.empty() ? name : prefix_ + "." + name); }
  Tensor param(const std::string& name, const Shape& shape) const { return ps_->add(full(name), shape); }
  Tensor state(const std::string& name, const Shape& shape, float init) const {
    return ps_->add_state(full(name), shape, init);
  }
  const std::string& prefix() const { return prefix_; }

 private:
  std::string full(const std::string& name) const { return prefix_.empty() ? name : prefix_ + "." + name; }
  ParameterSet* ps_;
  std::string prefix_;
};

// One row of a network description.
struct LayerInfo {
  std::string name;
  Shape output;
  int64_t params = 0;
};
using Trace = std::vector<LayerInfo>;

enum class Act { None, Relu, LeakyRelu, Sigmoid };

// How a network runs: Train normalises with the batch's statistics and updates the running
// ones; Infer uses the running statistics (validation, summaries, inference).
enum class Mode { Train, Infer };

// conv2d -> optional batch norm -> activation. With batch norm the conv has no bias.
struct ConvBlock {
  std::string name;
  Tensor weight, bias;
  std::optional<ops::BatchNorm2d> bn;
  ops::Conv2dParams p;
  Act act = Act::Relu;

  ConvBlock() = default;
  // "Same" padding: dilation * (k - 1) / 2.
  ConvBlock(const Scope& s, int64_t cin, int64_t cout, int k, int stride, int dilation, bool batch_norm, Act act);
  Tensor operator()(Graph& g, const Tensor& x, Mode mode, Trace* trace = nullptr) const;
  int64_t param_count() const;
};

// conv_transpose2d (kernel 4, stride 2, padding 1: doubles the size) -> optional BN -> act.
struct UpconvBlock {
  std::string name;
  Tensor weight, bias;
  std::optional<ops::BatchNorm2d> bn;
  Act act = Act::Relu;

  UpconvBlock() = default;
  UpconvBlock(const Scope& s, int64_t cin, int64_t cout, bool batch_norm, Act act);
  Tensor operator()(Graph& g, const Tensor& x, Mode mode, Trace* trace = nullptr) const;
  int64_t param_count() const;
};

Tensor activate(Graph& g, const Tensor& x, Act act);

// Channel count under a width multiplier (at least 1).
int64_t scaled(int64_t channels, double width);

// x resized (nearest) to h x w when it differs: decoders meet encoder features whose size was
// rounded up by a stride-2 convolution.
Tensor match_size(Graph& g, const Tensor& x, int64_t h, int64_t w);

}  // namespace epc::nets
