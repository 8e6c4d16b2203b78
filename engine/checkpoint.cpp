#include "engine/checkpoint.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <set>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "engine/atomic_file.hpp"
#include "engine/error.hpp"
#include "engine/optim.hpp"
#include "engine/parameters.hpp"

namespace epc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string where(const fs::path& f) { return "checkpoint " + f.string(); }

}  // namespace

void write_safetensors(const fs::path& file, const SafeTensors& st) {
  static_assert(sizeof(float) == 4);
  json header = json::object();
  if (!st.metadata.empty()) header["__metadata__"] = st.metadata;
  uint64_t at = 0;
  for (const auto& [name, t] : st.tensors) {
    if (name == "__metadata__") throw Error(where(file) + ": a tensor may not be named __metadata__");
    if (int64_t(t.data.size()) != t.shape.numel())
      throw Error(where(file) + ": tensor '" + name + "' has " + std::to_string(t.data.size()) +
                  " values for shape " + t.shape.str());
    const uint64_t bytes = t.data.size() * 4;
    header[name] = {{"dtype", "F32"}, {"shape", t.shape.dims()}, {"data_offsets", {at, at + bytes}}};
    at += bytes;
  }
  std::string text = header.dump();
  while ((8 + text.size()) % 8 != 0) text += ' ';  // data starts 8-byte aligned
  const uint64_t n = text.size();
  uint8_t len[8];
  for (int i = 0; i < 8; ++i) len[i] = uint8_t(n >> (8 * i));  // little-endian on any host
  std::error_code ec;
  if (!file.parent_path().empty()) fs::create_directories(file.parent_path(), ec);
  // The host is little-endian (x86, ARM as run); the static_assert above pins float32.
  std::vector<std::span<const char>> parts{{reinterpret_cast<const char*>(len), 8}, {text.data(), text.size()}};
  for (const auto& [name, t] : st.tensors) parts.emplace_back(reinterpret_cast<const char*>(t.data.data()), t.data.size() * 4);
  write_file_atomically(file, parts);
}

namespace {

std::string adam_key(const CheckpointPart& part, const std::string& what) {
  return part.optimizer.empty() ? "adam." + what : "adam." + part.optimizer + "." + what;
}

}  // namespace

void save_checkpoint(const fs::path& file, const std::vector<CheckpointPart>& parts,
                     const std::map<std::string, std::string>& metadata) {
  SafeTensors st;
  st.metadata = metadata;
  auto put = [&](const std::string& name, const Tensor& t, Context& c) {
    if (!st.tensors.emplace(name, HostArray{t.shape(), t.download(c)}).second)
      throw Error(where(file) + ": tensor '" + name + "' appears in two parts of the checkpoint");
  };
  for (const CheckpointPart& part : parts) {
    Context& c = part.params->ctx();
    for (const Tensor& p : part.params->params()) put(p.name(), p, c);
    for (const Tensor& s : part.params->states()) put(s.name(), s, c);
    if (!part.adam) continue;
    st.metadata[adam_key(part, "step")] = std::to_string(part.adam->step());
    for (const Tensor& p : part.params->params()) {
      put(adam_key(part, "m." + p.name()), part.adam->moment(0, p), c);
      put(adam_key(part, "v." + p.name()), part.adam->moment(1, p), c);
    }
  }
  write_safetensors(file, st);
}

void save_checkpoint(const fs::path& file, ParameterSet& params, const std::map<std::string, std::string>& metadata,
                     const Adam* adam) {
  save_checkpoint(file, {{&params, const_cast<Adam*>(adam), ""}}, metadata);
}

std::map<std::string, std::string> load_checkpoint(const fs::path& file, const std::vector<CheckpointPart>& parts) {
  SafeTensors st = read_safetensors(file);
  // Check everything first, so that a bad file changes nothing.
  std::vector<std::pair<Tensor, const HostArray*>> plan;
  auto want = [&](const std::string& name, const Tensor& t) {
    auto it = st.tensors.find(name);
    if (it == st.tensors.end()) throw Error(where(file) + ": missing tensor '" + name + "'");
    if (it->second.shape != t.shape())
      throw Error(where(file) + ": tensor '" + name + "' has shape " + it->second.shape.str() + ", the network expects " +
                  t.shape().str());
    plan.emplace_back(t, &it->second);
  };
  std::vector<uint64_t> steps(parts.size(), 0);
  bool optimizer_skipped = false;
  for (size_t i = 0; i < parts.size(); ++i) {
    const CheckpointPart& part = parts[i];
    for (const Tensor& p : part.params->params()) want(p.name(), p);
    for (const Tensor& s : part.params->states()) want(s.name(), s);
    if (!part.adam) {
      optimizer_skipped = true;
      continue;
    }
    const std::string key = adam_key(part, "step");
    auto it = st.metadata.find(key);
    if (it == st.metadata.end()) throw Error(where(file) + ": no optimizer state (" + key + ") to resume from");
    try {
      size_t used = 0;
      steps[i] = std::stoull(it->second, &used);
      if (used != it->second.size()) throw std::invalid_argument("trailing characters");
    } catch (const std::exception&) {
      throw Error(where(file) + ": " + key + " '" + printable(it->second) + "' is not a number");
    }
    for (const Tensor& p : part.params->params()) {
      want(adam_key(part, "m." + p.name()), part.adam->moment(0, p));
      want(adam_key(part, "v." + p.name()), part.adam->moment(1, p));
    }
  }
  // Every tensor of the file must be used (optimizer moments may be skipped when not resuming).
  std::set<const HostArray*> used;
  for (const auto& entry : plan) used.insert(entry.second);
  for (const auto& [name, t] : st.tensors)
    if (!used.count(&t) && !(optimizer_skipped && name.rfind("adam.", 0) == 0))
      throw Error(where(file) + ": tensor '" + printable(name) + "' does not belong to this network");
  for (const auto& [target, host] : plan) target.upload(parts.front().params->ctx(), host->data);
  for (size_t i = 0; i < parts.size(); ++i)
    if (parts[i].adam) parts[i].adam->set_step(steps[i]);
  return st.metadata;
}

std::map<std::string, std::string> load_checkpoint(const fs::path& file, ParameterSet& params, Adam* adam) {
  return load_checkpoint(file, {{&params, adam, ""}});
}

}  // namespace epc
