// epc-allreduce-bench: what the gradient sum of data-parallel training costs per step, for each
// stage's trained parameter set of a config's model (docs/training.md, "Data-parallel training").
//   mpirun -np N epc-allreduce-bench --config configs/kitti.yaml [--repeats 10]
// For each set: its bytes, the median time of GradientSync's step (download of the gradient
// buckets, the rank-ordered sum, the mean, upload) split into the sum over ranks and the rest,
// and, for comparison, MPI_Allreduce (whose summation order MPI does not fix) on the same buffers.
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "dist/communicator.hpp"
#include "dist/mpi_communicator.hpp"
#include "engine/context.hpp"
#include "nets/model.hpp"
#include "train/config.hpp"
#include "train/gradient_sync.hpp"
#include "train/stage_graph.hpp"

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  epc::dist::MpiCommunicator comm(&argc, &argv);
  CLI::App app{"epc-allreduce-bench: the per-step gradient sum of data-parallel training"};
  std::string config_file;
  int repeats = 10;
  app.add_option("--config", config_file, "YAML config: its model's parameter sets are summed")->required();
  app.add_option("--repeats", repeats, "timed steps per set (after one warm-up)");
  CLI11_PARSE(app, argc, argv);
  try {
    const epc::train::TrainConfig config = epc::train::read_config(config_file);
    epc::ContextOptions co = epc::ContextOptions::from_env();
    if (!co.device) co.device = epc::dist::device_for_local_rank(comm.local_rank(), epc::Context::list_devices());
    epc::Context ctx(co);
    epc::nets::Model model(ctx, config.model);
    if (comm.root())
      std::printf("%s; %s\n%-12s %10s %8s %14s %12s %16s\n", comm.describe().c_str(), ctx.summary().c_str(), "set",
                  "MiB", "buckets", "rank sum ms", "host ms", "MPI_Allreduce ms");
    for (epc::train::ParamGroup group : {epc::train::ParamGroup::Geometry, epc::train::ParamGroup::Flow}) {
      epc::ParameterSet& params = epc::train::parameters(model, group);
      epc::train::GradientSync sync(params, comm, 1);
      std::vector<double> sum_s, host_s, mpi_s;
      std::vector<std::vector<float>> buffers;
      for (const epc::Bucket& b : params.buckets()) buffers.emplace_back(size_t(b.floats), 1.0f);
      for (int r = 0; r <= repeats; ++r) {
        comm.barrier();
        sync.add_micro_batch();
        sync.finish_step();
        comm.barrier();
        const auto t0 = std::chrono::steady_clock::now();
        for (auto& buf : buffers)
          MPI_Allreduce(MPI_IN_PLACE, buf.data(), int(buf.size()), MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
        const double mpi = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (r == 0) continue;  // warm-up
        sum_s.push_back(sync.allreduce_seconds());
        host_s.push_back(sync.host_seconds());
        mpi_s.push_back(mpi);
      }
      if (comm.root())
        std::printf("%-12s %10.1f %8zu %14.2f %12.2f %16.2f\n",
                    group == epc::train::ParamGroup::Flow ? "flow" : "geometry", double(sync.bytes()) / double(1 << 20),
                    params.buckets().size(), 1e3 * median(sum_s), 1e3 * median(host_s), 1e3 * median(mpi_s));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "epc-allreduce-bench: rank %d: %s\n", comm.rank(), e.what());
    comm.abort(1);
  }
  return 0;
}
