#pragma once
// Graph: the autograd tape over a Recorder. Ops record their forward dispatches at once
// and push a backward closure; backward(loss) runs the closures in reverse order, which
// record the backward dispatches into the same command buffer. The first gradient that
// reaches a tensor is written, later ones are accumulated (fixed order, so deterministic).
// A whole training step (inputs, forward, loss, backward, optimizer) is one Graph, run()
// as often as wanted with new input data.
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "engine/error.hpp"
#include "engine/recorder.hpp"
#include "engine/tensor.hpp"

namespace epc {

class Context;
class ParameterSet;

struct GraphOptions {
  bool profile = false;  // timestamp every dispatch; Graph::profile() after run()
  // Activations and gradients whose lifetimes in the step do not overlap share memory
  // (docs/engine.md, "Memory reuse"). EPC_MEMORY_REUSE=0 turns it off for every graph.
  bool memory_reuse = true;
};

// What finish() did with the graph's own tensors (those of alloc(), op outputs, gradients).
struct GraphMemory {
  size_t shared_tensors = 0, kept_tensors = 0;  // placed in the arenas / given memory of their own
  uint64_t shared_bytes = 0;                    // the shared ones' sizes summed: the need without reuse
  uint64_t arena_bytes = 0;                     // what they occupy
  uint64_t peak_live_bytes = 0;                 // their most bytes live at one command: the least possible arena
  uint64_t kept_bytes = 0;
  size_t arenas = 0;
};

// Where a backward closure puts the gradient of one input: write it, or add to it.
struct GradTarget {
  Tensor grad;
  bool accumulate = false;
};

class Graph {
 public:
  Graph(Context& ctx, GraphOptions options = {});
  ~Graph();
  Graph(const Graph&) = delete;
  Graph& operator=(const Graph&) = delete;

  Context& ctx() { return ctx_; }
  Recorder& rec() { return *rec_; }

  // A tensor the host fills before each run() with set_input (through a staging copy
  // recorded here when tensor memory is not host-mapped: the discrete memory policy).
  Tensor input(const Shape& shape, const std::string& name);
  void set_input(const Tensor& input, std::span<const float> values);
  // A tensor whose value the host reads after run() with read(), which refuses tensors that
  // were not fetched on every device. Where tensor memory is not host-mapped (the discrete
  // policy) finish() records the download copy.
  void fetch(const Tensor& t);
  std::vector<float> read(const Tensor& t);

  // A fresh activation (or gradient) tensor, owned by this step. With memory reuse its memory
  // is bound by finish(): shared with tensors of disjoint lifetimes unless the host can still
  // reach it (fetched, or a handle to it held outside the graph) or its first command only reads it.
  Tensor alloc(const Shape& shape, const std::string& name);

  // Makes the parameters' gradients the views of the set's gradient buckets, so that the
  // optimizer finds them there.
  void use_parameters(ParameterSet& params);

  // Autograd. Ops call record_backward only when one of their inputs requires a gradient.
  void record_backward(const std::string& op, std::vector<Tensor> outputs, std::function<void(Graph&)> fn);
  bool needs_grad(std::initializer_list<Tensor> inputs) const;
  // The gradient flowing into t, or an undefined tensor when none reached it.
  Tensor grad(const Tensor& t) const;
  // Where to put the gradient for t (allocated on first use).
  GradTarget grad_target(const Tensor& t);
  void backward(const Tensor& loss);
  bool backward_done() const { return backward_done_; }

  // Called right before each submit (e.g. the optimizer writes its step count).
  void on_before_run(std::function<void()> fn) { before_run_.push_back(std::move(fn)); }

  void finish();
  void submit();
  void wait();
  void run() { submit(); wait(); }
  std::vector<OpProfile> profile() const { return rec_->profile(); }
  bool memory_reuse() const { return reuse_; }
  const GraphMemory& memory() const { return memory_; }

  // Guards one op: if the op throws after recording part of its commands, the graph is
  // poisoned so that it can no longer run, instead of replaying a half-recorded op.
  class OpScope {
   public:
    OpScope(Graph& g, const char* op);
    ~OpScope();
   private:
    Graph& g_;
    const char* op_;
    size_t commands_;
    int exceptions_;
  };

 private:
  struct Entry {
    std::string op;
    std::vector<Tensor> outputs;
    std::function<void(Graph&)> fn;
  };
  struct GradState {
    Tensor grad;
    bool written = false;
  };
  struct Transfer {
    Tensor device;
    std::shared_ptr<class Allocation> staging;
  };

  void bind_memory();

  Context& ctx_;
  bool reuse_;
  GraphMemory memory_;
  std::unique_ptr<Recorder> rec_;
  std::vector<Entry> tape_;
  std::map<uint64_t, GradState> grads_;
  std::vector<Tensor> parameters_;
  std::map<uint64_t, Transfer> inputs_, outputs_;
  std::vector<std::function<void()>> before_run_;
  bool backward_done_ = false;
};

}  // namespace epc
