#pragma once
// The three training stages of EPC (sec. 3.2, 4.1) as data: what each trains, what it reads
// and how its loader is set up. Everything that differs between stages is in this table; the
// loss each stage records is in train/stage_graph.cpp.
#include <cstdint>

#include "data/loader.hpp"
#include "train/config.hpp"

namespace epc::train {

enum class Stage { DepthMotion = 0, Flow = 1, Hmp = 2 };

// The parameter set a stage trains (each has its own Adam); the other set is read only.
enum class ParamGroup { Geometry, Flow };  // DepthNet + MotionNet; FlowNet

struct StageSpec {
  Stage stage;
  const char* name;
  ParamGroup trains;
  StageConfig TrainConfig::*schedule;  // steps, lr, batch, decay
  bool temporal_prev;  // reads I_t-1 (MotionNet's first source)
  // Reads [I_t; I_t+1] and [I_t+1; I_t] stacked along N: both flow directions (and, in the hmp
  // stage, D_t and D_t+1) run as one batch of 2N, which halves the dispatches.
  bool stacked_pair;
  bool stereo;         // the right image as a source (eq. 6) when the config is stereo
  uint64_t seed_salt;  // loader seed = config seed * 1000003 + salt
};

inline constexpr StageSpec kStageSpecs[] = {
    {Stage::DepthMotion, "depth_motion", ParamGroup::Geometry, &TrainConfig::depth_motion, true, false, true, 0},
    {Stage::Flow, "flow", ParamGroup::Flow, &TrainConfig::flow, false, true, false, 1},
    {Stage::Hmp, "hmp", ParamGroup::Geometry, &TrainConfig::hmp_stage, true, true, true, 2},
};

const StageSpec& stage_spec(Stage s);
inline const char* stage_name(Stage s) { return stage_spec(s).name; }
inline const StageConfig& stage_config(const TrainConfig& c, Stage s) { return c.*stage_spec(s).schedule; }
// Whether the stage reads the stereo image: the spec allows it and the config asks for it.
inline bool uses_stereo(const TrainConfig& c, const StageSpec& s) { return c.stereo && s.stereo; }
// The stage's steps; 0 switches it off.
inline int64_t stage_steps(const TrainConfig& c, const StageSpec& s) { return (c.*s.schedule).steps; }

// What the loader of `rank` of `ranks` must provide for a stage: its grad_accumulation
// micro-batches of every global batch (ranks x grad_accumulation batches), rank-major, so that
// rank r's micro-batch k is batch r K + k of the global batch. One rank with K = 1: every
// batch in order, as a single process always read.
data::LoaderOptions loader_options(const TrainConfig& c, const StageSpec& s, int ranks = 1, int rank = 0);

}  // namespace epc::train
