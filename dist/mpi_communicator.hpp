#pragma once
// The Communicator over MPI_COMM_WORLD (built when CMake finds MPI: EPC_HAVE_MPI). Constructing
// it initialises MPI, destroying it finalises; epc-train's main owns the one instance.
#include <memory>

#include "dist/communicator.hpp"

namespace epc::dist {

class MpiCommunicator final : public Communicator {
 public:
  MpiCommunicator(int* argc, char*** argv);
  ~MpiCommunicator() override;
  MpiCommunicator(const MpiCommunicator&) = delete;
  MpiCommunicator& operator=(const MpiCommunicator&) = delete;

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  int local_rank() const override { return local_rank_; }
  int local_size() const override { return local_size_; }
  // A deterministic reduce-scatter and allgather: rank c owns chunk c of x; an MPI_Alltoallv
  // brings it every rank's copy of that chunk, it folds them in rank order (add_in_place), and
  // an MPI_Allgatherv returns the folded chunks to everyone. Each rank sends and receives
  // 2 (N - 1) / N of x, what a ring allreduce moves, but the order of the sum is fixed.
  void sum_in_rank_order(std::span<float> x) override;
  std::vector<double> allgather(std::span<const double> mine) override;
  void barrier() override;
  [[noreturn]] void abort(int code) override;
  std::string describe() const override;

 private:
  int rank_ = 0, size_ = 1, local_rank_ = 0, local_size_ = 1, nodes_ = 1;
  std::vector<float> gathered_;  // sum_in_rank_order's receive buffer, kept between calls
};

}  // namespace epc::dist
