#pragma once
// The ranks of a data-parallel run and the few collectives training needs. A process started
// without a launcher gets the local communicator (size 1: no MPI anywhere); under mpirun or
// srun, epc-train opens the MPI one (dist/mpi_communicator.hpp). Sums are deterministic: a left
// fold in rank order, so every rank holds bitwise the same result, and N ranks give what one
// process folding the same N values in the same order gives (docs/training.md, "Data-parallel
// training").
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "engine/context.hpp"

namespace epc::dist {

class Communicator {
 public:
  virtual ~Communicator() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // This rank's index among the ranks of its node (which of the node's GPUs it takes).
  virtual int local_rank() const = 0;
  virtual int local_size() const = 0;
  bool root() const { return rank() == 0; }

  // x becomes ((x_0 + x_1) + x_2) + ... + x_{N-1} over the ranks' x (in float, add_in_place),
  // on every rank. Every rank passes the same length.
  virtual void sum_in_rank_order(std::span<float> x) = 0;
  // Every rank's `mine` (the same length on every rank), concatenated in rank order.
  virtual std::vector<double> allgather(std::span<const double> mine) = 0;
  virtual void barrier() = 0;
  // Ends every rank of the job now: for a failure only this rank knows of, which would
  // otherwise leave the others waiting in their next collective.
  [[noreturn]] virtual void abort(int code) = 0;
  virtual std::string describe() const = 0;  // "1 process", "MPI, 4 ranks on 2 nodes"
};

// Size 1: the collectives return their input, and abort() exits.
class LocalCommunicator final : public Communicator {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  int local_rank() const override { return 0; }
  int local_size() const override { return 1; }
  void sum_in_rank_order(std::span<float>) override {}
  std::vector<double> allgather(std::span<const double> mine) override { return {mine.begin(), mine.end()}; }
  void barrier() override {}
  [[noreturn]] void abort(int code) override;
  std::string describe() const override { return "1 process"; }
};

// The one fold of every gradient sum, on one rank or over ranks: acc[i] = acc[i] + x[i].
void add_in_place(std::span<float> acc, std::span<const float> x);
// x[i] = x[i] / n (the mean of n summed parts), the same on every rank.
void divide_in_place(std::span<float> x, float n);

// Whether a launcher (mpirun, srun) started this process, from the variables it sets:
// OMPI_COMM_WORLD_SIZE, PMIX_RANK, PMI_RANK or SLURM_PROCID. Only then MPI is initialised.
bool launched_by_mpi();

// The Vulkan device (an index of Context::list_devices()) for the rank with this node-local
// rank: the devices of the best type present (rank_devices' order: discrete GPUs before
// integrated, CPU devices last), taken in turn, so 8 ranks on 8 GPUs get one each and 2 ranks
// on one lavapipe share it. Empty when there are no devices.
std::optional<uint32_t> device_for_local_rank(int local_rank, const std::vector<DeviceInfo>& devices);

}  // namespace epc::dist
