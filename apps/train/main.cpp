// epc-train: the EPC training procedure (docs/training.md).
//   epc-train --config configs/tiny.yaml --data DIR --out RUN_DIR [--resume] [--init FILE] [--device N] [--steps N]
//   mpirun -np N epc-train ...        data-parallel: one Vulkan device per rank, rank 0 writes
//   epc-train --config-reference      every config key, its default, range and meaning (Markdown)
#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "dist/communicator.hpp"
#include "engine/context.hpp"
#include "engine/error.hpp"
#include "train/config.hpp"
#include "train/trainer.hpp"
#ifdef EPC_HAVE_MPI
#include "dist/mpi_communicator.hpp"
#endif

namespace {

// MPI only when a launcher started this process: a plain run makes no MPI call at all.
std::unique_ptr<epc::dist::Communicator> open_communicator(int* argc, char*** argv) {
  if (epc::dist::launched_by_mpi()) {
#ifdef EPC_HAVE_MPI
    return std::make_unique<epc::dist::MpiCommunicator>(argc, argv);
#else
    std::fprintf(stderr, "epc-train: started by an MPI launcher, but built without MPI: running as one process "
                         "(install libopenmpi-dev and rebuild for data-parallel training)\n");
#endif
  }
  return std::make_unique<epc::dist::LocalCommunicator>();
}

}  // namespace

int main(int argc, char** argv) {
  std::unique_ptr<epc::dist::Communicator> comm;
  try {
    comm = open_communicator(&argc, &argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "epc-train: %s\n", e.what());
    return 1;
  }
  CLI::App app{"epc-train: unsupervised depth, motion and flow training (Every Pixel Counts)"};
  std::string config_file, data_dir, out_dir, init;
  int device = -1;
  bool resume = false, quiet = false, print_config = false, reference = false, profile = false;
  int64_t steps = -1;
  app.add_option("--config", config_file, "YAML config (configs/*.yaml)")->check(CLI::ExistingFile);
  app.add_option("--data", data_dir, "training data: a KITTI raw root (epc-synth writes one)");
  app.add_option("--out", out_dir, "run folder: checkpoints, metrics.jsonl, summaries");
  app.add_flag("--resume", resume, "continue from the run folder's last checkpoint (bitwise exact; the same number of ranks)");
  app.add_option("--init", init, "start from these weights (model or checkpoint) instead of the seeded init")
      ->check(CLI::ExistingFile);
  app.add_option("--device", device,
                 "Vulkan device index (default: the best one, EPC_DEVICE; under mpirun the node-local rank's GPU)");
  app.add_option("--steps", steps, "stop after this many steps in all (over the stages; resume continues)");
  app.add_flag("--quiet", quiet, "no progress output");
  app.add_flag("--profile", profile, "time every dispatch; write RUN_DIR/profile_<stage>.txt per stage");
  app.add_flag("--print-config", print_config, "print the full configuration with defaults and exit");
  app.add_flag("--config-reference", reference, "print every config key with its default, range and meaning (Markdown) and exit");
  CLI11_PARSE(app, argc, argv);
  const bool root = comm->root();
  try {
    if (reference) {
      if (root) std::printf("%s", epc::train::config_reference().c_str());
      return 0;
    }
    if (config_file.empty()) throw epc::Error("--config is required");
    const epc::train::TrainConfig config = epc::train::read_config(config_file);
    if (print_config) {
      if (root) std::printf("%s\n", epc::train::to_json(config).dump(2).c_str());
      return 0;
    }
    if (data_dir.empty() || out_dir.empty()) throw epc::Error("--data and --out are required");
    epc::ContextOptions co = epc::ContextOptions::from_env();
    if (device >= 0) co.device = uint32_t(device);
    if (!co.device && comm->size() > 1) co.device = epc::dist::device_for_local_rank(comm->local_rank(), epc::Context::list_devices());
    epc::Context ctx(co);
    quiet = quiet || !root;
    if (!quiet) std::printf("epc-train: %s on %s (%s)\n", config.name.c_str(), ctx.summary().c_str(), comm->describe().c_str());
    epc::train::TrainOptions o;
    o.data_dir = data_dir;
    o.out_dir = out_dir;
    o.resume = resume;
    o.init = init;
    o.quiet = quiet;
    o.profile = profile;
    o.comm = comm.get();
    if (steps >= 0) o.max_steps = steps;
    const epc::train::TrainResult r = epc::train::train(ctx, config, o);
    if (!quiet)
      std::printf("epc-train: %lld steps, %s; last checkpoint %s\n", static_cast<long long>(r.steps_done),
                  r.finished ? "schedule complete" : "stopped early", r.last_checkpoint.string().c_str());
    return 0;
  } catch (const epc::train::RunStopped& e) {  // every rank stops; one says why
    if (e.reporter()) std::fprintf(stderr, "epc-train: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    if (comm->size() == 1) {
      std::fprintf(stderr, "epc-train: %s\n", e.what());
      return 1;
    }
    // Only this rank knows: say so, then end the others, which would wait in their next collective.
    const std::string what = e.what();
    if (what.rfind("rank ", 0) == 0) std::fprintf(stderr, "epc-train: %s\n", what.c_str());
    else std::fprintf(stderr, "epc-train: rank %d: %s\n", comm->rank(), what.c_str());
    std::fflush(stderr);
    comm->abort(1);
  }
}
