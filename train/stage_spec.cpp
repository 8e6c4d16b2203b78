#include "train/stage_spec.hpp"

namespace epc::train {

const StageSpec& stage_spec(Stage s) { return kStageSpecs[size_t(s)]; }

data::LoaderOptions loader_options(const TrainConfig& c, const StageSpec& s, int ranks, int rank) {
  data::LoaderOptions o;
  o.batch_size = (c.*s.schedule).batch;
  o.width = int(c.model.width);
  o.height = int(c.model.height);
  o.shuffle = true;
  o.seed = c.seed * 1000003ull + s.seed_salt;
  o.augment = c.data.augment;
  o.stereo = uses_stereo(c, s);
  o.keep_unjittered = c.data.augment;
  o.threads = c.data.threads;
  o.thread_nice = c.data.thread_nice;
  const int k = c.train.grad_accumulation;
  o.shards = ranks * k;
  o.shard_begin = rank * k;
  o.shard_end = (rank + 1) * k;
  return o;
}

}  // namespace epc::train
