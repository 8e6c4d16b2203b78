// epc-train: the EPC training procedure (docs/training.md).
//   epc-train --config configs/tiny.yaml --data DIR --out RUN_DIR [--resume] [--init FILE] [--device N] [--steps N]
//   epc-train --config-reference      every config key, its default, range and meaning (Markdown)
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "train/config.hpp"
#include "train/trainer.hpp"

int main(int argc, char** argv) {
  CLI::App app{"epc-train: unsupervised depth, motion and flow training (Every Pixel Counts)"};
  std::string config_file, data_dir, out_dir, init;
  int device = -1;
  bool resume = false, quiet = false, print_config = false, reference = false, profile = false;
  int64_t steps = -1;
  app.add_option("--config", config_file, "YAML config (configs/*.yaml)")->check(CLI::ExistingFile);
  app.add_option("--data", data_dir, "training data: a KITTI raw root (epc-synth writes one)");
  app.add_option("--out", out_dir, "run folder: checkpoints, metrics.jsonl, summaries");
  app.add_flag("--resume", resume, "continue from the run folder's last checkpoint (bitwise exact)");
  app.add_option("--init", init, "start from these weights (model or checkpoint) instead of the seeded init")
      ->check(CLI::ExistingFile);
  app.add_option("--device", device, "Vulkan device index (default: the best one; EPC_DEVICE)");
  app.add_option("--steps", steps, "stop after this many steps in all (over the stages; resume continues)");
  app.add_flag("--quiet", quiet, "no progress output");
  app.add_flag("--profile", profile, "time every dispatch; write RUN_DIR/profile_<stage>.txt per stage");
  app.add_flag("--print-config", print_config, "print the full configuration with defaults and exit");
  app.add_flag("--config-reference", reference, "print every config key with its default, range and meaning (Markdown) and exit");
  CLI11_PARSE(app, argc, argv);
  try {
    if (reference) {
      std::printf("%s", epc::train::config_reference().c_str());
      return 0;
    }
    if (config_file.empty()) throw epc::Error("--config is required");
    const epc::train::TrainConfig config = epc::train::read_config(config_file);
    if (print_config) {
      std::printf("%s\n", epc::train::to_json(config).dump(2).c_str());
      return 0;
    }
    if (data_dir.empty() || out_dir.empty()) throw epc::Error("--data and --out are required");
    epc::ContextOptions co = epc::ContextOptions::from_env();
    if (device >= 0) co.device = uint32_t(device);
    epc::Context ctx(co);
    if (!quiet) std::printf("epc-train: %s on %s\n", config.name.c_str(), ctx.summary().c_str());
    epc::train::TrainOptions o;
    o.data_dir = data_dir;
    o.out_dir = out_dir;
    o.resume = resume;
    o.init = init;
    o.quiet = quiet;
    o.profile = profile;
    if (steps >= 0) o.max_steps = steps;
    const epc::train::TrainResult r = epc::train::train(ctx, config, o);
    if (!quiet)
      std::printf("epc-train: %lld steps, %s; last checkpoint %s\n", static_cast<long long>(r.steps_done),
                  r.finished ? "schedule complete" : "stopped early", r.last_checkpoint.string().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "epc-train: %s\n", e.what());
    return 1;
  }
}
