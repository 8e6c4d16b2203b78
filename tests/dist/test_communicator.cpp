// The communicator's pieces that need no MPI: the local (size 1) one, the fold every gradient
// sum uses, launcher detection and each rank's device choice.
#include <gtest/gtest.h>

#include <cstdlib>
#include <vector>

#include "dist/communicator.hpp"
#include "engine/error.hpp"

namespace epc::dist {
namespace {

DeviceInfo device(uint32_t index, VkPhysicalDeviceType type, bool compute = true) {
  DeviceInfo d;
  d.index = index;
  d.type = type;
  d.has_compute_queue = compute;
  return d;
}

TEST(Communicator, LocalIsOneRankWhoseCollectivesReturnTheirInput) {
  LocalCommunicator c;
  EXPECT_EQ(c.rank(), 0);
  EXPECT_EQ(c.size(), 1);
  EXPECT_TRUE(c.root());
  std::vector<float> x{1.5f, -2.0f};
  c.sum_in_rank_order(x);
  EXPECT_EQ(x, (std::vector<float>{1.5f, -2.0f}));
  const std::vector<double> mine{3.0, 4.0};
  EXPECT_EQ(c.allgather(mine), mine);
  c.barrier();
  EXPECT_EQ(c.describe(), "1 process");
}

// The fold is a left fold in float: (a + b) + c, which is not a + (b + c) in general; every rank
// count and accumulation gets this one order.
TEST(Communicator, FoldIsALeftFoldInFloat) {
  const float a = 1e8f, b = -1e8f, c = 1.0f;
  std::vector<float> acc{a};
  add_in_place(acc, std::vector<float>{b});
  add_in_place(acc, std::vector<float>{c});
  EXPECT_EQ(acc[0], (a + b) + c);
  EXPECT_NE(acc[0], a + (b + c));
  std::vector<float> x{3.0f, 1.0f};
  divide_in_place(x, 3.0f);
  EXPECT_EQ(x[0], 1.0f);
  EXPECT_EQ(x[1], 1.0f / 3.0f);
  EXPECT_THROW(add_in_place(acc, std::vector<float>{1.0f, 2.0f}), Error);
}

TEST(Communicator, LaunchersAreRecognisedByTheirVariables) {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "SLURM_PROCID"}) unsetenv(v);
  EXPECT_FALSE(launched_by_mpi());
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "SLURM_PROCID"}) {
    setenv(v, "0", 1);
    EXPECT_TRUE(launched_by_mpi()) << v;
    unsetenv(v);
  }
}

TEST(Communicator, EachLocalRankTakesADeviceOfTheBestTypeInTurn) {
  const std::vector<DeviceInfo> node{device(0, VK_PHYSICAL_DEVICE_TYPE_CPU),
                                     device(1, VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU),
                                     device(2, VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU),
                                     device(3, VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU)};
  EXPECT_EQ(device_for_local_rank(0, node), 1u);
  EXPECT_EQ(device_for_local_rank(1, node), 3u);
  EXPECT_EQ(device_for_local_rank(2, node), 1u);  // more ranks than GPUs: they share
  // lavapipe alone: every rank on it.
  const std::vector<DeviceInfo> cpu{device(0, VK_PHYSICAL_DEVICE_TYPE_CPU)};
  EXPECT_EQ(device_for_local_rank(0, cpu), 0u);
  EXPECT_EQ(device_for_local_rank(1, cpu), 0u);
  // A GPU without a compute queue is passed over.
  const std::vector<DeviceInfo> odd{device(0, VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU, false),
                                    device(1, VK_PHYSICAL_DEVICE_TYPE_CPU)};
  EXPECT_EQ(device_for_local_rank(0, odd), 1u);
  EXPECT_FALSE(device_for_local_rank(0, {}).has_value());
}

}  // namespace
}  // namespace epc::dist
