#include "dist/communicator.hpp"

#include <cstdlib>

#include "engine/error.hpp"

namespace epc::dist {

void LocalCommunicator::abort(int code) { std::exit(code); }

void add_in_place(std::span<float> acc, std::span<const float> x) {
  if (acc.size() != x.size())
    throw Error("add_in_place: " + std::to_string(acc.size()) + " and " + std::to_string(x.size()) + " floats");
  for (size_t i = 0; i < acc.size(); ++i) acc[i] = acc[i] + x[i];
}

void divide_in_place(std::span<float> x, float n) {
  for (float& v : x) v = v / n;
}

bool launched_by_mpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "SLURM_PROCID"})
    if (const char* v = std::getenv(name); v && *v) return true;
  return false;
}

std::optional<uint32_t> device_for_local_rank(int local_rank, const std::vector<DeviceInfo>& devices) {
  std::vector<uint32_t> ranked;
  for (uint32_t i : rank_devices(devices))
    if (devices[i].has_compute_queue) ranked.push_back(i);
  if (ranked.empty() || local_rank < 0) return std::nullopt;
  std::vector<uint32_t> best;
  for (uint32_t i : ranked)
    if (devices[i].type == devices[ranked.front()].type) best.push_back(i);
  return best[size_t(local_rank) % best.size()];
}

}  // namespace epc::dist
