// Velodyne scans (.bin), read and projected into a small image as the Eigen-split ground truth is.
#include "data/velodyne.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("scan.bin", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] {
    const auto points = epc::data::read_velodyne_bin(file);
    // A KITTI-like velodyne -> camera 2 matrix (x forward -> z), at 64x32 pixels.
    epc::data::Matrix34d P;
    P << 30, -60, 0, 0, 16, 0, -60, 0, 1, 0, 0, 0;
    (void)epc::data::project_velodyne(points, P, 64, 32);
  });
  return 0;
}
