#include "nets/fold.hpp"

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "engine/error.hpp"

namespace epc::nets {
namespace {

// "P.conv.weight" -> ("P", "conv", "weight"); false for names of another form.
bool split_conv_name(const std::string& name, std::string& block, std::string& kind, std::string& leaf) {
  for (const char* k : {".conv.", ".upconv."}) {
    const size_t at = name.rfind(k);
    if (at == std::string::npos) continue;
    leaf = name.substr(at + std::string(k).size());
    if (leaf != "weight" && leaf != "bias") continue;
    block = name.substr(0, at);
    kind = std::string(k).substr(1, std::string(k).size() - 2);
    return true;
  }
  return false;
}

}  // namespace

void fold_batch_norm(Context& ctx, const ParameterSet& trained, ParameterSet& folded, float eps) {
  if (!trained.materialized() || !folded.materialized())
    throw Error("fold_batch_norm: both parameter sets must be materialized");
  std::map<std::string, Tensor> source;
  for (const std::vector<Tensor>* list : {&trained.params(), &trained.states()})
    for (const Tensor& t : *list) source.emplace(t.name(), t);
  auto find = [&](const std::string& name) -> const Tensor& {
    auto it = source.find(name);
    if (it == source.end()) throw Error("fold_batch_norm: the trained network has no tensor '" + name + "'");
    return it->second;
  };
  // The trained tensor of the same name and shape as t.
  auto counterpart = [&](const Tensor& t) -> const Tensor& {
    const Tensor& s = find(t.name());
    if (s.shape() != t.shape())
      throw Error("fold_batch_norm: '" + t.name() + "' is " + s.shape().str() + " in the trained network, " +
                  t.shape().str() + " in the folded one");
    return s;
  };
  // Per block with batch norm: s = gamma / sqrt(var + eps) and beta - mean * s.
  struct Fold {
    std::vector<double> scale, shift;
  };
  std::map<std::string, Fold> folds;
  auto fold_of = [&](const std::string& block) -> const Fold* {
    if (!source.count(block + ".bn.weight")) return nullptr;
    auto [it, fresh] = folds.try_emplace(block);
    if (fresh) {
      const std::vector<float> gamma = find(block + ".bn.weight").download(ctx), beta = find(block + ".bn.bias").download(ctx),
                               mean = find(block + ".bn.running_mean").download(ctx),
                               var = find(block + ".bn.running_var").download(ctx);
      for (size_t c = 0; c < gamma.size(); ++c) {
        const double s = double(gamma[c]) / std::sqrt(double(var[c]) + double(eps));
        it->second.scale.push_back(s);
        it->second.shift.push_back(double(beta[c]) - double(mean[c]) * s);
      }
    }
    return &it->second;
  };

  for (const std::vector<Tensor>* list : {&folded.params(), &folded.states()})
    for (const Tensor& t : *list) {
      std::string block, kind, leaf;
      const Fold* f = split_conv_name(t.name(), block, kind, leaf) ? fold_of(block) : nullptr;
      std::vector<float> values;
      if (!f) {
        values = counterpart(t).download(ctx);
      } else if (leaf == "bias") {  // the conv before a batch norm has no bias of its own
        values.assign(f->shift.begin(), f->shift.end());
        if (int64_t(values.size()) != t.numel())
          throw Error("fold_batch_norm: '" + t.name() + "' has " + std::to_string(t.numel()) + " channels, its batch norm " +
                      std::to_string(values.size()));
      } else {
        values = counterpart(t).download(ctx);
        // conv weights are [OC, C, KH, KW], transposed-conv weights [C_in, OC, KH, KW].
        const Shape& s = t.shape();
        const int64_t oc_dim = kind == "upconv" ? 1 : 0, oc = s[oc_dim], inner = s[2] * s[3];
        if (oc != int64_t(f->scale.size()))
          throw Error("fold_batch_norm: '" + t.name() + "' has " + std::to_string(oc) + " output channels, its batch norm " +
                      std::to_string(f->scale.size()));
        for (int64_t i = 0; i < t.numel(); ++i) {
          const int64_t o = oc_dim == 0 ? i / (s[1] * inner) : (i / inner) % oc;
          values[size_t(i)] = float(double(values[size_t(i)]) * f->scale[size_t(o)]);
        }
      }
      folded.upload(t.name(), values);
    }
}

}  // namespace epc::nets
