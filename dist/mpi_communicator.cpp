#include "dist/mpi_communicator.hpp"

#include <mpi.h>

#include <climits>
#include <cstdlib>

#include "engine/error.hpp"

namespace epc::dist {
namespace {

void check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int n = 0;
  MPI_Error_string(rc, text, &n);
  throw Error(std::string(what) + ": " + std::string(text, size_t(n)));
}

int count(size_t n, const char* what) {
  if (n > size_t(INT_MAX)) throw Error(std::string(what) + ": " + std::to_string(n) + " elements exceed one MPI call");
  return int(n);
}

}  // namespace

MpiCommunicator::MpiCommunicator(int* argc, char*** argv) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (initialised) throw Error("MPI is already initialised (one MpiCommunicator per process)");
  // A rank waiting in a collective yields its core instead of polling: the device driver (all
  // of lavapipe) needs the cores, and a step's few collectives are not latency bound. Open MPI
  // reads it at MPI_Init; a value set by the user wins.
  ::setenv("OMPI_MCA_mpi_yield_when_idle", "1", 0);
  // Only the main thread calls MPI (the loader's threads never do).
  int provided = 0;
  check(MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  // A failed MPI call ends the job (the default); the checks above turn any other return
  // into an Error.
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_ARE_FATAL);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  MPI_Comm node;  // the ranks sharing this node's memory: its local rank picks the GPU
  check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &node), "MPI_Comm_split_type");
  MPI_Comm_rank(node, &local_rank_);
  MPI_Comm_size(node, &local_size_);
  MPI_Comm_free(&node);
  int first_on_node = local_rank_ == 0 ? 1 : 0;
  check(MPI_Allreduce(&first_on_node, &nodes_, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD), "MPI_Allreduce");
}

MpiCommunicator::~MpiCommunicator() { MPI_Finalize(); }

void MpiCommunicator::sum_in_rank_order(std::span<float> x) {
  if (size_ == 1) return;
  const size_t n = size_t(size_);
  std::vector<int> lengths(n), offsets(n);
  for (size_t c = 0; c < n; ++c) {  // chunk c: [c * len / n, (c + 1) * len / n)
    const size_t begin = x.size() * c / n, end = x.size() * (c + 1) / n;
    offsets[c] = count(begin, "sum_in_rank_order");
    lengths[c] = count(end - begin, "sum_in_rank_order");
  }
  const size_t mine = size_t(lengths[size_t(rank_)]);
  gathered_.resize(mine * n);
  std::vector<int> recv_lengths(n, int(mine)), recv_offsets(n);
  for (size_t r = 0; r < n; ++r) recv_offsets[r] = count(r * mine, "sum_in_rank_order");
  check(MPI_Alltoallv(x.data(), lengths.data(), offsets.data(), MPI_FLOAT, gathered_.data(), recv_lengths.data(),
                      recv_offsets.data(), MPI_FLOAT, MPI_COMM_WORLD),
        "MPI_Alltoallv");
  const std::span<float> own = x.subspan(size_t(offsets[size_t(rank_)]), mine);
  for (size_t i = 0; i < mine; ++i) own[i] = gathered_[i];
  for (size_t r = 1; r < n; ++r) add_in_place(own, std::span<const float>(gathered_).subspan(r * mine, mine));
  check(MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, x.data(), lengths.data(), offsets.data(), MPI_FLOAT,
                       MPI_COMM_WORLD),
        "MPI_Allgatherv");
}

std::vector<double> MpiCommunicator::allgather(std::span<const double> mine) {
  std::vector<double> all(mine.size() * size_t(size_));
  check(MPI_Allgather(mine.data(), count(mine.size(), "allgather"), MPI_DOUBLE, all.data(),
                      count(mine.size(), "allgather"), MPI_DOUBLE, MPI_COMM_WORLD),
        "MPI_Allgather");
  return all;
}

void MpiCommunicator::barrier() { check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier"); }

void MpiCommunicator::abort(int code) {
  MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);  // not reached: MPI_Abort does not return
}

std::string MpiCommunicator::describe() const {
  return "MPI, " + std::to_string(size_) + " rank" + (size_ == 1 ? "" : "s") + " on " + std::to_string(nodes_) +
         " node" + (nodes_ == 1 ? "" : "s");
}

}  // namespace epc::dist
