#include "engine/graph.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/memory.hpp"
#include "engine/memory_plan.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/parameters.hpp"

namespace epc {

namespace {

bool reuse_allowed_by_env() {
  const char* s = std::getenv("EPC_MEMORY_REUSE");
  if (!s || !*s || std::strcmp(s, "1") == 0) return true;
  if (std::strcmp(s, "0") == 0) return false;
  throw Error(std::string("EPC_MEMORY_REUSE must be 0 or 1, not '") + s + "'");
}

}  // namespace

Graph::Graph(Context& ctx, GraphOptions options)
    : ctx_(ctx),
      reuse_(options.memory_reuse && reuse_allowed_by_env()),
      rec_(std::make_unique<Recorder>(ctx, RecorderOptions{options.profile})) {}

Graph::~Graph() = default;

Graph::OpScope::OpScope(Graph& g, const char* op)
    : g_(g), op_(op), commands_(g.rec().command_count()), exceptions_(std::uncaught_exceptions()) {}

Graph::OpScope::~OpScope() {
  if (std::uncaught_exceptions() > exceptions_ && g_.rec().command_count() != commands_)
    g_.rec().poison(std::string("op '") + op_ + "' failed after recording part of its work");
}

Tensor Graph::alloc(const Shape& shape, const std::string& name) {
  return reuse_ ? Tensor::unbound(ctx_, shape, name) : Tensor::empty(ctx_, shape, name);
}

Tensor Graph::input(const Shape& shape, const std::string& name) {
  Tensor t = Tensor::empty(ctx_, shape, name);  // the host writes it between replays
  Transfer tr{t, nullptr};
  if (!t.host_ptr()) {
    tr.staging = ctx_.allocator().allocate(t.bytes(), MemoryKind::Upload, name + " (upload staging)");
    rec_->copy("upload " + name, tr.staging->buffer(), tr.staging->offset(), t.buffer(), t.offset(), t.bytes());
  }
  inputs_[t.id()] = tr;
  return t;
}

void Graph::set_input(const Tensor& input, std::span<const float> values) {
  auto it = inputs_.find(input.id());
  if (it == inputs_.end()) throw Error("set_input: '" + input.name() + "' is not an input of this graph");
  if (int64_t(values.size()) != input.numel())
    throw Error("set_input '" + input.name() + "' " + input.shape().str() + ": got " + std::to_string(values.size()) +
                " values, expected " + std::to_string(input.numel()));
  rec_->wait();  // the previous replay may still read the old values
  void* dst = it->second.staging ? it->second.staging->mapped() : input.host_ptr();
  std::memcpy(dst, values.data(), input.bytes());
}

void Graph::fetch(const Tensor& t) {
  if (rec_->finished()) throw Error("fetch '" + t.name() + "': the graph is already finished");
  outputs_.emplace(t.id(), Transfer{t, nullptr});
}

std::vector<float> Graph::read(const Tensor& t) {
  rec_->wait();
  // fetch() is required on every device, also where tensor memory is host-mapped: code that
  // forgot it would work on a CPU device and fail on the first discrete GPU.
  auto it = outputs_.find(t.id());
  if (it == outputs_.end()) throw Error("read '" + t.name() + "': call fetch() on it before the graph is finished");
  const void* src = t.host_ptr();
  if (!src) {
    if (!it->second.staging) throw Error("read '" + t.name() + "': run the graph first");
    src = it->second.staging->mapped();
  }
  std::vector<float> out(size_t(t.numel()));
  std::memcpy(out.data(), src, t.bytes());
  return out;
}

void Graph::use_parameters(ParameterSet& params) {
  if (!params.materialized()) throw Error("use_parameters: materialize() the parameter set first");
  for (const Tensor& p : params.params()) {
    grads_[p.id()] = GradState{params.grad(p), false};
    parameters_.push_back(p);
  }
}

bool Graph::needs_grad(std::initializer_list<Tensor> inputs) const {
  return std::any_of(inputs.begin(), inputs.end(), [](const Tensor& t) { return t.defined() && t.requires_grad(); });
}

void Graph::record_backward(const std::string& op, std::vector<Tensor> outputs, std::function<void(Graph&)> fn) {
  if (backward_done_) throw Error(op + ": recorded after backward(); record the whole forward first");
  for (Tensor& o : outputs) o.set_requires_grad(true);
  tape_.push_back({op, std::move(outputs), std::move(fn)});
}

Tensor Graph::grad(const Tensor& t) const {
  auto it = grads_.find(t.id());
  if (it == grads_.end() || !it->second.written) return {};
  return it->second.grad;
}

GradTarget Graph::grad_target(const Tensor& t) {
  auto& st = grads_[t.id()];
  if (!st.grad.defined()) st.grad = alloc(t.shape(), t.name() + ".grad");
  GradTarget target{st.grad, st.written};
  st.written = true;
  return target;
}

void Graph::backward(const Tensor& loss) {
  if (backward_done_) throw Error("backward: called twice on one graph");
  if (loss.numel() != 1) throw Error("backward: the loss must have one element, got shape " + loss.shape().str());
  if (!loss.requires_grad()) throw Error("backward: loss '" + loss.name() + "' does not depend on any parameter");
  backward_done_ = true;
  try {
    GradTarget seed = grad_target(loss);
    ops::fill(*this, seed.grad, 1.0f);
    for (auto it = tape_.rbegin(); it != tape_.rend(); ++it) {
      bool reached = std::any_of(it->outputs.begin(), it->outputs.end(),
                                 [&](const Tensor& o) { return grad(o).defined(); });
      if (reached) it->fn(*this);
    }
    // Parameters the loss does not depend on get a zero gradient, not last step's.
    for (const Tensor& p : parameters_)
      if (!grad(p).defined()) ops::fill(*this, grad_target(p).grad, 0.0f);
  } catch (const std::exception& e) {
    rec_->poison(std::string("backward failed: ") + e.what());
    throw;
  }
  tape_.clear();  // closures hold tensors; the recording keeps what it needs alive
}

// The lifetime of a storage (a tensor and its views) is the first to the last command that
// binds it. A storage may share memory only if nothing but this graph can reach it: every
// reference to it and to its tensors is one of the recording's bindings or of the gradient
// table (so no handle outside, no fetch(), no closure), and its first command writes it (one
// that only reads would expect the previous replay's values). A first command that reads and
// writes (a partial write bound read-write, an accumulation) counts as a write: before it the
// contents are undefined (Tensor::empty) with or without reuse.
void Graph::bind_memory() {
  struct Storage {
    std::shared_ptr<Allocation> storage;
    size_t first = 0, last = 0;
    bool written_first = false;
    std::vector<std::shared_ptr<TensorImpl>> tensors;
  };
  std::vector<Storage> storages;
  std::map<const Allocation*, size_t> index;
  std::map<const TensorImpl*, long> refs;  // references held by the recording and the gradient table
  auto note = [&](const std::shared_ptr<TensorImpl>& impl) -> Storage* {
    const auto at = index.find(impl->storage.get());
    if (at == index.end()) return nullptr;
    Storage& s = storages[at->second];
    if (refs[impl.get()]++ == 0) s.tensors.push_back(impl);
    return &s;
  };
  rec_->for_each_binding([&](size_t command, const Binding& b) {
    const auto& impl = b.tensor.shared();
    if (!impl->storage || !impl->storage->unbound()) return;
    if (index.emplace(impl->storage.get(), storages.size()).second)
      storages.push_back({impl->storage, command, command, false, {}});
    Storage& s = *note(impl);
    s.last = command;
    if (command == s.first) s.written_first |= b.access != Access::Read;
  });
  for (const auto& [id, st] : grads_)
    if (st.grad.defined() && st.grad.impl()->storage) note(st.grad.shared());

  // A storage's bytes are free again only after the first barrier that follows its last use:
  // a new tenant from there on is ordered after it by that barrier, so reuse adds none.
  const std::vector<size_t> barriers = rec_->barrier_points();
  auto free_from = [&](size_t last) {
    const auto next = std::upper_bound(barriers.begin(), barriers.end(), last);
    return next == barriers.end() ? rec_->command_count() : *next;
  };
  std::vector<Lifetime> lifetimes;
  std::vector<Allocation*> placed;
  for (Storage& s : storages) {
    // Holders of the storage: its tensors and `s.storage`; of each tensor: `refs` and `s.tensors`.
    bool reachable = s.storage.use_count() > long(s.tensors.size()) + 1;
    for (const auto& impl : s.tensors) reachable |= impl.use_count() > refs[impl.get()] + 1;
    if (reachable || !s.written_first) {
      s.storage->bind_alone();
      ++memory_.kept_tensors;
      memory_.kept_bytes += s.storage->size();
    } else {
      lifetimes.push_back({s.storage->size(), s.first, free_from(s.last) - 1});
      placed.push_back(s.storage.get());
    }
  }
  if (lifetimes.empty()) return;
  Allocator& allocator = ctx_.allocator();
  const MemoryPlan plan = plan_memory(lifetimes, allocator.alignment(), allocator.max_arena_bytes());
  std::vector<std::shared_ptr<Allocation>> arenas;
  for (size_t a = 0; a < plan.arena_bytes.size(); ++a) {
    arenas.push_back(allocator.arena(plan.arena_bytes[a], "graph arena " + std::to_string(a) + " (" +
                                                              std::to_string(lifetimes.size()) + " tensors)"));
    memory_.arena_bytes += plan.arena_bytes[a];
  }
  for (size_t i = 0; i < placed.size(); ++i) {
    placed[i]->bind_shared(arenas[plan.placements[i].arena], plan.placements[i].offset);
    memory_.shared_bytes += lifetimes[i].bytes;
  }
  std::vector<std::pair<size_t, int64_t>> events;  // (command, +bytes at the first use, -bytes after the last)
  for (const Lifetime& l : lifetimes) {
    events.push_back({l.first, int64_t(l.bytes)});
    events.push_back({l.last + 1, -int64_t(l.bytes)});
  }
  std::sort(events.begin(), events.end());  // at one command the ends (negative) come first
  int64_t live = 0;
  for (const auto& [command, bytes] : events) {
    live += bytes;
    memory_.peak_live_bytes = std::max(memory_.peak_live_bytes, uint64_t(live));
  }
  memory_.shared_tensors = placed.size();
  memory_.arenas = arenas.size();
}

void Graph::finish() {
  if (rec_->finished()) return;
  tape_.clear();  // unreached closures hold tensors that nothing will read
  if (reuse_ && !rec_->poisoned()) bind_memory();
  for (auto& [id, tr] : outputs_) {
    if (tr.device.host_ptr()) continue;
    tr.staging = ctx_.allocator().allocate(tr.device.bytes(), MemoryKind::Download,
                                            tr.device.name() + " (download staging)");
    rec_->copy("download " + tr.device.name(), tr.device.buffer(), tr.device.offset(), tr.staging->buffer(),
               tr.staging->offset(), tr.device.bytes());
  }
  rec_->finish();
}

void Graph::submit() {
  if (!rec_->finished()) finish();
  rec_->wait();
  for (auto& fn : before_run_) fn();
  rec_->submit();
}

void Graph::wait() { rec_->wait(); }

}  // namespace epc
