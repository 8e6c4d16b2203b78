// KITTI disparity and depth maps (uint16 grey PNG, value / 256): one reader for both.
#include "data/kitti_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = epc::fuzz::write_file("map.png", epc::fuzz::as_text(data, size));
  epc::fuzz::reads_or_rejects([&] { (void)epc::data::read_kitti_scalar_png(file); });
  return 0;
}
