#pragma once
// Checkpoints in the safetensors format (https://github.com/huggingface/safetensors):
// 8-byte little-endian header length, a JSON header {name: {dtype, shape, data_offsets}} plus
// "__metadata__" (string -> string), then the raw little-endian data. Python users open them
// with `safetensors.numpy.load_file`. Writes are atomic and durable (engine/atomic_file.hpp); reads
// check every field and name the offending tensor.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "engine/tensor.hpp"

namespace epc {

class ParameterSet;
class Adam;

struct HostArray {
  Shape shape;
  std::vector<float> data;
};

struct SafeTensors {
  std::map<std::string, HostArray> tensors;
  std::map<std::string, std::string> metadata;
};

void write_safetensors(const std::filesystem::path& file, const SafeTensors& st);
SafeTensors read_safetensors(const std::filesystem::path& file);

// One parameter set of a checkpoint and, optionally, its optimizer. A model trained in stages
// keeps one set per group of networks trained together, each with its own Adam; `optimizer`
// names that Adam's entries: moments "adam.<optimizer>.m.<param>", "adam.<optimizer>.v.<param>"
// and metadata "adam.<optimizer>.step" (empty name: "adam.m.<param>" and "adam.step").
struct CheckpointPart {
  ParameterSet* params = nullptr;
  Adam* adam = nullptr;
  std::string optimizer;
};

// Parameters and states of every part (and each given Adam's moments and step) to one file.
void save_checkpoint(const std::filesystem::path& file, const std::vector<CheckpointPart>& parts,
                     const std::map<std::string, std::string>& metadata = {});
// Loads every parameter and state of every part (all must be present with the same shapes;
// tensors of no part are an error, except optimizer entries of parts loaded without an Adam),
// and the moments and step of each given Adam. Returns the metadata. On error nothing changes.
std::map<std::string, std::string> load_checkpoint(const std::filesystem::path& file,
                                                   const std::vector<CheckpointPart>& parts);

// Parameters and states of `params` (and Adam's moments and step when given) to a file.
void save_checkpoint(const std::filesystem::path& file, ParameterSet& params,
                     const std::map<std::string, std::string>& metadata = {}, const Adam* adam = nullptr);
// Loads every parameter and state of `params` (all must be present with the same shapes;
// extra tensors are an error too) and, when given, Adam's moments and step. Returns the
// metadata. On error nothing is modified.
std::map<std::string, std::string> load_checkpoint(const std::filesystem::path& file, ParameterSet& params,
                                                   Adam* adam = nullptr);

}  // namespace epc
