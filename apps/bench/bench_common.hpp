#pragma once
// Shared pieces of epc-bench: the process-wide Context and the loop that replays a
// recorded Graph as a Google Benchmark body.
#include <benchmark/benchmark.h>

#include "engine/context.hpp"
#include "engine/graph.hpp"

namespace epc::bench {

Context& ctx();

// Replays g once per iteration (wall time of submit + wait, as manual time) and reports
// GFLOP/s and GB/s counters from the given per-replay work.
void run_graph(benchmark::State& state, Graph& g, double flops, double bytes);

// Fills every input of a benchmark with deterministic pseudo-random values.
void fill_random(Context& c, const Tensor& t, uint32_t seed);
// The same for a graph input (set_input: on memory the host cannot map, an input is copied in
// from its staging buffer at every replay, so an upload to the tensor itself would be lost).
void fill_input(Graph& g, const Tensor& input, uint32_t seed);

// Prints which kernel each conv2d pass records for representative layers on this device.
void print_variant_table(Context& c);

}  // namespace epc::bench
